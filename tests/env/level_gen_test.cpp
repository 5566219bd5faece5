// Level generators: every level obeys its generator's rules, is solvable, and the random
// choices cover their allowed ranges.
#include <fmt/format.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <map>
#include <set>
#include <string>

#include "env/env_test_util.h"
#include "mira/env/frozenlake.h"
#include "mira/env/minigrid.h"
#include "mira/env/minigrid_levels.h"

namespace mira::env {
namespace {

MiniGridEnv Make(const std::string& name, int size = 0) {
  EnvParams p;
  p.name = name;
  p.size = size;
  return MiniGridEnv(p);
}

int Manhattan(Pos a, Pos b) { return std::abs(a.x - b.x) + std::abs(a.y - b.y); }

// Every cell of the outer ring is a grey wall.
bool HasWallRing(const GridCore& g) {
  for (int x = 0; x < g.width; ++x) {
    if (!(g.At(x, 0) == kGreyWall) || !(g.At(x, g.height - 1) == kGreyWall)) return false;
  }
  for (int y = 0; y < g.height; ++y) {
    if (!(g.At(0, y) == kGreyWall) || !(g.At(g.width - 1, y) == kGreyWall)) return false;
  }
  return true;
}

// DoorKey's rules; returns the split column and the door row.
std::pair<int, int> CheckDoorKeyRules(const MiniGridEnv& env, int n) {
  const GridCore& g = env.Core();
  REQUIRE(g.width == n);
  REQUIRE(g.height == n);
  REQUIRE(HasWallRing(g));
  CHECK(g.At(n - 2, n - 2) == Cell{kGoal, kGreen, 0, 0});
  int split = -1;
  int door_y = -1;
  int keys = 0;
  for (int x = 1; x < n - 1; ++x) {
    int walls = 0;
    for (int y = 1; y < n - 1; ++y) {
      const Cell& c = g.At(x, y);
      if (c.type == kWall) ++walls;
      if (c.type == kDoor) {
        CHECK(c == Cell{kDoor, kYellow, kLocked, 0});
        door_y = y;
      }
      if (c.type == kKey) {
        CHECK(c.colour == kYellow);
        ++keys;
      }
    }
    if (walls > 0) {
      CHECK(split == -1);  // one wall column only
      split = x;
      CHECK(walls == n - 3);  // all of it but the door
      CHECK(g.At(x, door_y).type == kDoor);
    }
  }
  CHECK(keys == 1);
  CHECK(split >= 2);
  CHECK(split <= n - 3);
  CHECK(door_y >= 1);
  CHECK(door_y <= n - 3);
  const Pos agent = env.AgentPos();
  CHECK(agent.x < split);
  CHECK(g.At(agent.x, agent.y).type == kEmpty);
  for (int y = 1; y < n - 1; ++y) {
    for (int x = split + 1; x < n - 1; ++x) {
      const uint8_t t = g.At(x, y).type;
      if (env.GetTask() == Task::kDoorKey) CHECK((t == kEmpty || t == kGoal));
      CHECK(t != kKey);
    }
  }
  CHECK(env.Mission() == "use the key to open the door and then get to the goal");
  return {split, door_y};
}

TEST_CASE("DoorKey levels obey the generator and cover every split, door row and direction",
          "[env][levels]") {
  for (const int n : {5, 6, 8, 16}) {
    MiniGridEnv env = Make("doorkey", n);
    std::set<int> splits, doors, dirs, agent_xs;
    std::set<std::pair<int, int>> key_cells;
    for (uint64_t seed = 0; seed < 400; ++seed) {
      env.Reset(seed);
      const auto [split, door_y] = CheckDoorKeyRules(env, n);
      splits.insert(split);
      doors.insert(door_y);
      dirs.insert(env.Direction());
      agent_xs.insert(env.AgentPos().x);
      for (int x = 1; x < split; ++x) {
        for (int y = 1; y < n - 1; ++y) {
          if (env.CellAt(x, y).type == kKey) key_cells.insert({x, y});
        }
      }
      if (seed < (n == 16 ? 4u : 15u)) CHECK(testing::ShortestSolution(env) > 0);
    }
    INFO("size " << n);
    CHECK(static_cast<int>(splits.size()) == n - 4);  // 2 .. n-3
    CHECK(static_cast<int>(doors.size()) == n - 3);   // 1 .. n-3
    CHECK(dirs.size() == 4);
    CHECK(static_cast<int>(agent_xs.size()) == n - 4);  // 1 .. n-4 (largest split n-3)
    if (n == 5) CHECK(key_cells.size() == 3);           // the key can be on every left cell
  }
}

TEST_CASE("LavaCrossing has N full rivers with one gap each, never at a crossing",
          "[env][levels]") {
  struct Case {
    int size;
    int rivers;
  };
  for (const Case c : {Case{9, 1}, Case{9, 2}, Case{9, 3}, Case{11, 5}, Case{9, 6}}) {
    EnvParams p;
    p.name = "lavacrossing";
    p.size = c.size;
    p.rivers = c.rivers;
    MiniGridEnv env(p);
    const int s = c.size;
    std::set<std::string> river_sets;
    std::set<int> gap_rows;
    for (uint64_t seed = 0; seed < 300; ++seed) {
      env.Reset(seed);
      const GridCore& g = env.Core();
      REQUIRE(HasWallRing(g));
      CHECK(env.AgentPos() == Pos{1, 1});
      CHECK(env.Direction() == 0);
      CHECK(g.At(s - 2, s - 2).type == kGoal);
      // A line is a river when it holds lava; lava appears nowhere else.
      std::set<int> vertical, horizontal;
      for (int x = 1; x < s - 1; ++x) {
        for (int y = 1; y < s - 1; ++y) {
          if (g.At(x, y).type != kLava) continue;
          CHECK(g.At(x, y).colour == kRed);
          const bool on_v = x % 2 == 0 && x <= s - 3;
          const bool on_h = y % 2 == 0 && y <= s - 3;
          CHECK((on_v || on_h));
          // It belongs to a river whose whole line is lava but for one gap.
          int lava_v = 0, lava_h = 0;
          for (int k = 1; k < s - 1; ++k) {
            lava_v += g.At(x, k).type == kLava;
            lava_h += g.At(k, y).type == kLava;
          }
          if (on_v && lava_v >= s - 3) vertical.insert(x);
          if (on_h && lava_h >= s - 3) horizontal.insert(y);
        }
      }
      CHECK(static_cast<int>(vertical.size() + horizontal.size()) == c.rivers);
      std::string key;
      for (int x : vertical) {
        int gaps = 0;
        for (int y = 1; y < s - 1; ++y) {
          if (g.At(x, y).type == kLava) continue;
          ++gaps;
          CHECK(horizontal.count(y) == 0);  // not at a crossing
          if (c.rivers == 1) gap_rows.insert(y);
        }
        CHECK(gaps == 1);
        key += fmt::format("v{}", x);
      }
      for (int y : horizontal) {
        int gaps = 0;
        for (int x = 1; x < s - 1; ++x) {
          if (g.At(x, y).type == kLava) continue;
          ++gaps;
          CHECK(vertical.count(x) == 0);
          if (c.rivers == 1) gap_rows.insert(x);
        }
        CHECK(gaps == 1);
        key += fmt::format("h{}", y);
      }
      river_sets.insert(key);
      if (seed < 20) CHECK(testing::ShortestSolution(env) > 0);
    }
    INFO("S" << c.size << "N" << c.rivers);
    if (c.rivers == 1) {
      CHECK(static_cast<int>(river_sets.size()) == 2 * ((s - 3) / 2));  // every candidate river
      CHECK(static_cast<int>(gap_rows.size()) == s - 2);                // gap anywhere 1..S-2
    }
    if (c.rivers < 2 * ((s - 3) / 2)) CHECK(river_sets.size() > 1);  // all rivers: one set
  }
}

TEST_CASE("RedBlueDoors places closed red and blue doors on the inner room's walls",
          "[env][levels]") {
  for (const int size : {6, 8}) {
    MiniGridEnv env = Make("redbluedoors", size);
    std::set<int> red_rows, blue_rows;
    for (uint64_t seed = 0; seed < 300; ++seed) {
      env.Reset(seed);
      const GridCore& g = env.Core();
      REQUIRE(g.width == 2 * size);
      REQUIRE(g.height == size);
      REQUIRE(HasWallRing(g));
      const int left = size / 2;
      const int right = left + size - 1;
      int doors = 0;
      for (int x = 0; x < g.width; ++x) {
        for (int y = 0; y < g.height; ++y) {
          const Cell& c = g.At(x, y);
          const bool inner_wall =
              (x == left || x == right) || ((y == 0 || y == size - 1) && x >= left && x <= right);
          if (c.type == kDoor) {
            ++doors;
            CHECK(c.state == kClosed);
            CHECK(y >= 1);
            CHECK(y <= size - 2);
            if (c.colour == kRed) {
              CHECK(x == left);
              red_rows.insert(y);
            } else {
              CHECK(c.colour == kBlue);
              CHECK(x == right);
              blue_rows.insert(y);
            }
          } else if (inner_wall) {
            CHECK(c.type == kWall);
          } else if (x > 0 && y > 0 && x < g.width - 1 && y < g.height - 1) {
            CHECK(c.type == kEmpty);
          }
        }
      }
      CHECK(doors == 2);
      CHECK(GridCore::X(g.red_door) == left);
      CHECK(GridCore::X(g.blue_door) == right);
      const Pos a = env.AgentPos();
      CHECK(a.x > left);
      CHECK(a.x < right);
      CHECK(env.Mission() == "open the red door then the blue door");
      if (seed < 15) CHECK(testing::ShortestSolution(env) > 0);
    }
    CHECK(static_cast<int>(red_rows.size()) == size - 2);
    CHECK(static_cast<int>(blue_rows.size()) == size - 2);
  }
}

TEST_CASE("GoToRedBall places objects away from the agent, reachable, targets every red ball",
          "[env][levels]") {
  struct Case {
    int num_dists;
    bool grey;
  };
  for (const Case c : {Case{7, false}, Case{0, false}, Case{7, true}}) {
    EnvParams p;
    p.name = "redball";
    p.num_distractors = c.num_dists;
    p.grey = c.grey;
    MiniGridEnv env(p);
    int several = 0;
    std::set<int> types;
    constexpr int kSeeds = 600;
    for (uint64_t seed = 0; seed < kSeeds; ++seed) {
      env.Reset(seed);
      const GridCore& g = env.Core();
      REQUIRE(g.width == 8);
      REQUIRE(HasWallRing(g));
      CHECK(env.MaxSteps() == 64);
      int objects = 0;
      int red_balls = 0;
      for (int x = 1; x < 7; ++x) {
        for (int y = 1; y < 7; ++y) {
          const Cell& cell = g.At(x, y);
          if (cell.type == kEmpty) continue;
          ++objects;
          CHECK((cell.type == kKey || cell.type == kBall || cell.type == kBox));
          CHECK(Manhattan({x, y}, env.AgentPos()) >= 2);
          if (cell.type == kBall && cell.colour == kRed)
            ++red_balls;
          else if (c.grey)
            CHECK(cell.colour == kGrey);
          types.insert(cell.type);
        }
      }
      CHECK(objects == 1 + c.num_dists);
      CHECK(red_balls >= 1);
      CHECK(g.num_targets == red_balls);
      CHECK(AllObjectsReachable(g));
      CHECK(env.Mission() == (red_balls > 1 ? "go to a red ball" : "go to the red ball"));
      several += red_balls > 1;
      if (seed < 20) CHECK(testing::ShortestSolution(env) > 0);
    }
    if (c.num_dists == 7 && !c.grey) {
      // 1 - (17/18)^7 = 0.33 of the layouts have a second red ball (MiniGrid: 195 of 600).
      CHECK(several > kSeeds / 4);
      CHECK(several < kSeeds * 2 / 5);
      CHECK(types.size() == 3);
    } else {
      CHECK(several == 0);
    }
  }
}

TEST_CASE("Distracted DoorKey adds non-yellow balls and boxes by its documented rules",
          "[env][levels]") {
  for (const int n : {8, 6, 16}) {
    EnvParams p;
    p.name = "distracted_doorkey";
    p.size = n;
    MiniGridEnv env(p);
    const int count = ResolveParams(p).num_distractors;
    int left_side = 0;
    int right_side = 0;
    std::set<int> colours;
    for (uint64_t seed = 0; seed < 300; ++seed) {
      env.Reset(seed);
      const auto [split, door_y] = CheckDoorKeyRules(env, n);
      const GridCore& g = env.Core();
      int distractors = 0;
      for (int x = 1; x < n - 1; ++x) {
        for (int y = 1; y < n - 1; ++y) {
          const Cell& c = g.At(x, y);
          if (c.type != kBall && c.type != kBox) continue;
          ++distractors;
          CHECK(c.colour != kYellow);
          colours.insert(c.colour);
          CHECK(Manhattan({x, y}, env.AgentPos()) >= 2);
          CHECK(!(y == door_y && (x == split - 1 || x == split + 1)));
          (x < split ? left_side : right_side) += 1;
        }
      }
      CHECK(distractors == count);
      if (seed < (n == 16 ? 3u : 15u)) CHECK(testing::ShortestSolution(env) > 0);
    }
    CHECK(left_side > 0);
    CHECK(right_side > 0);
    CHECK(colours == std::set<int>{kRed, kGreen, kBlue, kPurple, kGrey});
  }
}

TEST_CASE("FrozenLake levels are the fixed map whatever the seed, and the goal is reachable",
          "[env][levels]") {
  for (const int side : {4, 8}) {
    EnvParams p;
    p.name = "frozenlake";
    p.size = side;
    p.slippery = false;
    FrozenLakeEnv env(p);
    env.Reset(0);
    const std::string first = env.Ascii();
    for (uint64_t seed = 1; seed < 20; ++seed) {
      env.Reset(seed);
      CHECK(env.Ascii() == first);
      CHECK(env.State() == 0);
    }
    // Breadth-first search over the deterministic table from the start.
    std::vector<int> dist(env.NumStates(), -1);
    std::vector<int> queue = {0};
    dist[0] = 0;
    for (size_t i = 0; i < queue.size(); ++i) {
      const int s = queue[i];
      if (env.Letter(s) == 'H' || env.Letter(s) == 'G') continue;
      for (int a = 0; a < 4; ++a) {
        const int next = env.Transitions(s, a)[0].next_state;
        if (dist[next] >= 0) continue;
        dist[next] = dist[s] + 1;
        queue.push_back(next);
      }
    }
    CHECK(dist[env.NumStates() - 1] == 2 * (side - 1));
  }
}

}  // namespace
}  // namespace mira::env
