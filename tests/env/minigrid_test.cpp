// The MiniGrid engine: observation against a slow reference, the step rules on hand-made
// states, state loading and export.
#include "mira/env/minigrid.h"

#include <catch2/catch.hpp>
#include <cstring>
#include <string>
#include <vector>

#include "env/env_test_util.h"
#include "mira/core/check.h"
#include "mira/core/rng.h"

namespace mira::env {
namespace {

using testing::Loaded;
using testing::Parse;

// Spec 5.2 literally: the two sweeps per row over a boolean mask.
uint32_t NaiveVisibilityRow(uint32_t vis, uint32_t transparent) {
  bool row[7];
  bool up[7] = {};
  for (int i = 0; i < 7; ++i) row[i] = (vis >> i) & 1;
  auto t = [&](int i) { return ((transparent >> i) & 1) != 0; };
  for (int i = 0; i <= 5; ++i) {
    if (!row[i] || !t(i)) continue;
    row[i + 1] = true;
    up[i + 1] = up[i] = true;
  }
  for (int i = 6; i >= 1; --i) {
    if (!row[i] || !t(i)) continue;
    row[i - 1] = true;
    up[i - 1] = up[i] = true;
  }
  uint32_t out = 0;
  for (int i = 0; i < 7; ++i) out |= (uint32_t(row[i]) << i) | (uint32_t(up[i]) << (i + 8));
  return out;
}

TEST_CASE("bit-parallel visibility equals the two-sweep rule for every row", "[env][minigrid]") {
  for (uint32_t vis = 0; vis < 128; ++vis) {
    for (uint32_t transparent = 0; transparent < 128; ++transparent) {
      INFO("vis " << vis << " transparent " << transparent);
      REQUIRE(VisibilityRow(vis, transparent) == NaiveVisibilityRow(vis, transparent));
    }
  }
}

// Spec 5 written out slowly: slice, rotate, process_vis on a mask, encode, carried object.
std::vector<uint8_t> NaiveObservation(const MiniGridEnv& env) {
  const GridCore& g = env.Core();
  const Pos a = g.AgentPos();
  const Pos f = kDirVec[g.dir];
  const Pos r{-f.y, f.x};
  Cell view[7][7];
  for (int vx = 0; vx < 7; ++vx) {
    for (int vy = 0; vy < 7; ++vy) {
      const int x = a.x + f.x * (6 - vy) + r.x * (vx - 3);
      const int y = a.y + f.y * (6 - vy) + r.y * (vx - 3);
      view[vx][vy] = g.InGrid(x, y) ? g.At(x, y) : kGreyWall;
    }
  }
  bool mask[7][7] = {};
  mask[3][6] = true;
  auto see = [&](int i, int j) {
    const Cell& c = view[i][j];
    return !(c.type == kWall || (c.type == kDoor && c.state != kOpen));
  };
  for (int j = 6; j >= 0; --j) {
    for (int i = 0; i < 6; ++i) {
      if (!mask[i][j] || !see(i, j)) continue;
      mask[i + 1][j] = true;
      if (j > 0) mask[i + 1][j - 1] = mask[i][j - 1] = true;
    }
    for (int i = 6; i >= 1; --i) {
      if (!mask[i][j] || !see(i, j)) continue;
      mask[i - 1][j] = true;
      if (j > 0) mask[i - 1][j - 1] = mask[i][j - 1] = true;
    }
  }
  std::vector<uint8_t> obs(kSymbolicObsSize, 0);
  for (int vx = 0; vx < 7; ++vx) {
    for (int vy = 0; vy < 7; ++vy) {
      Cell c = mask[vx][vy] ? view[vx][vy] : Cell{0, 0, 0, 0};
      if (vx == 3 && vy == 6) c = g.carrying;
      obs[3 * (vx * 7 + vy)] = c.type;
      obs[3 * (vx * 7 + vy) + 1] = c.colour;
      obs[3 * (vx * 7 + vy) + 2] = c.state;
    }
  }
  return obs;
}

TEST_CASE("symbolic observation equals the slow reference on every env and size",
          "[env][minigrid]") {
  struct Case {
    const char* name;
    int size;
  };
  const Case cases[] = {{"doorkey", 5},      {"doorkey", 16},     {"lavacrossing", 11},
                        {"redbluedoors", 8}, {"redball", 0},      {"distracted_doorkey", 16},
                        {"redbluedoors", 6}, {"lavacrossing", 9}, {"doorkey", 8}};
  core::Rng rng(7);
  for (const Case& c : cases) {
    EnvParams p;
    p.name = c.name;
    p.size = c.size;
    MiniGridEnv env(p);
    std::vector<uint8_t> obs(kSymbolicObsSize);
    for (uint64_t level = 0; level < 20; ++level) {
      env.Reset(level);
      for (int t = 0; t < 150 && !env.Done(); ++t) {
        env.WriteObs(ObsMode::kSymbolic, obs.data());
        INFO(c.name << " " << c.size << " level " << level << " t " << t << "\n" << env.Ascii());
        REQUIRE(obs == NaiveObservation(env));
        env.Step(static_cast<int>(rng.UniformInt(0, 7)));
      }
    }
  }
}

TEST_CASE("a locked door opens only with a key of its colour and never re-locks",
          "[env][minigrid]") {
  MiniGridState s = Parse(Task::kDoorKey, {"WWWWWWWWWW",  //
                                           "WW>>LY  WW",  //
                                           "WWWWWWWWWW"});
  s.carrying = {kKey, kRed, 0, 0};
  MiniGridEnv env = Loaded(s);
  env.Step(kToggle);  // wrong colour
  CHECK(env.CellAt(2, 1).state == kLocked);
  s.carrying = kEmptyCell;
  env.LoadState(s);
  env.Step(kToggle);  // no key
  CHECK(env.CellAt(2, 1).state == kLocked);
  s.carrying = {kKey, kYellow, 0, 0};
  env.LoadState(s);
  env.Step(kToggle);  // the right key unlocks and opens in one step, and is kept
  CHECK(env.CellAt(2, 1).state == kOpen);
  CHECK(env.Carrying().type == kKey);
  env.Step(kToggle);
  CHECK(env.CellAt(2, 1).state == kClosed);
  env.Step(kDrop);  // the key cannot be dropped onto a closed door
  CHECK(env.Carrying().type == kKey);
  env.Step(kToggle);
  CHECK(env.CellAt(2, 1).state == kOpen);
  env.Step(kDrop);  // nor onto an open one
  CHECK(env.Carrying().type == kKey);
  env.Step(kForward);
  CHECK(env.AgentPos() == Pos{2, 1});  // the agent stands in the open doorway
  env.Step(kDrop);
  CHECK(env.CellAt(3, 1).type == kKey);
  CHECK(env.Carrying().type == kEmpty);
}

TEST_CASE("left and right turn a quarter each way and forward moves along the facing",
          "[env][minigrid]") {
  // Directions 0 east, 1 south, 2 west, 3 north: left is dir + 3 mod 4, right dir + 1 mod 4.
  MiniGridEnv env = Loaded(Parse(Task::kDoorKey, {"WWWWWWWWWW",  //
                                                  "WW      WW",  //
                                                  "WW  >>  WW",  //
                                                  "WW      WW",  //
                                                  "WWWWWWWWWW"}));
  CHECK(env.Direction() == 0);
  env.Step(kLeft);
  CHECK(env.Direction() == 3);  // north
  env.Step(kForward);
  CHECK(env.AgentPos() == Pos{2, 1});
  env.Step(kLeft);
  CHECK(env.Direction() == 2);  // west
  env.Step(kRight);
  env.Step(kRight);
  CHECK(env.Direction() == 0);  // east again
  env.Step(kRight);
  CHECK(env.Direction() == 1);  // south
  env.Step(kForward);
  CHECK(env.AgentPos() == Pos{2, 2});
  for (int i = 0; i < 4; ++i) env.Step(kRight);
  CHECK(env.Direction() == 1);  // a full turn
}

TEST_CASE("pickup, drop and box toggling follow MiniGrid", "[env][minigrid]") {
  MiniGridEnv env = Loaded(Parse(Task::kDoorKey, {"WWWWWWWWWW",  //
                                                  "WW>>AB  WW",  //
                                                  "WW  BRGGWW",  //
                                                  "WWWWWWWWWW"}));
  env.Step(kPickup);
  CHECK(env.Carrying() == Cell{kBall, kBlue, 0, 0});
  CHECK(env.CellAt(2, 1).type == kEmpty);
  env.Step(kRight);  // facing (1, 2): empty
  env.Step(kLeft);
  env.Step(kForward);  // into the ball's old cell
  CHECK(env.AgentPos() == Pos{2, 1});
  env.Step(kRight);   // facing south: the red box at (2, 2)
  env.Step(kPickup);  // hands full: nothing happens
  CHECK(env.CellAt(2, 2).type == kBox);
  env.Step(kToggle);  // a box toggled is replaced by its (empty) contents
  CHECK(env.CellAt(2, 2).type == kEmpty);
  env.Step(kDrop);
  CHECK(env.CellAt(2, 2) == Cell{kBall, kBlue, 0, 0});
}

TEST_CASE("the success reward uses MiniGrid's operation order and max_steps", "[env][minigrid]") {
  MiniGridEnv env = Loaded(Parse(Task::kDoorKey,
                                 {"WWWWWWWWWW",  //
                                  "WW>>  GGWW",  //
                                  "WWWWWWWWWW"},
                                 300));
  env.Step(kLeft);
  env.Step(kRight);
  env.Step(kForward);
  const StepResult r = env.Step(kForward);
  CHECK(r.terminated);
  CHECK(r.reward == 1.0 - 0.9 * (4.0 / 300.0));
  CHECK(env.Done());
  CHECK_THROWS_AS(env.Step(kLeft), core::InternalError);
}

TEST_CASE("the last step can both succeed and truncate", "[env][minigrid]") {
  MiniGridEnv env = Loaded(Parse(Task::kDoorKey,
                                 {"WWWWWWWW",  //
                                  "WW>>GGWW"},
                                 1));
  const StepResult r = env.Step(kForward);
  CHECK(r.terminated);
  CHECK(r.truncated);
  CHECK(r.reward == 1.0 - 0.9 * (1.0 / 1.0));
}

TEST_CASE("walking into lava ends the episode with nothing", "[env][minigrid]") {
  MiniGridEnv env = Loaded(Parse(Task::kLavaCrossing, {"WWWWWWWW",  //
                                                       "WW>>VRWW"}));
  const StepResult r = env.Step(kForward);
  CHECK(r.terminated);
  CHECK(r.reward == 0.0);
  CHECK(env.AgentPos() == Pos{2, 1});
}

TEST_CASE("RedBlueDoors pays only for red then blue", "[env][minigrid]") {
  const std::vector<std::string> rows = {"WWWWWWWWWW",  //
                                         "WWDR>>DBWW",  //
                                         "WWWWWWWWWW"};
  MiniGridState s = Parse(Task::kRedBlueDoors, rows);
  s.red_door_pos = {1, 1};
  s.blue_door_pos = {3, 1};
  MiniGridEnv env = Loaded(s);
  StepResult r = env.Step(kToggle);  // blue first: failure
  CHECK(r.terminated);
  CHECK(r.reward == 0.0);

  env.LoadState(s);
  env.Step(kLeft);
  env.Step(kLeft);
  r = env.Step(kToggle);  // red opens: nothing ends
  CHECK(!r.terminated);
  env.Step(kRight);
  env.Step(kRight);
  r = env.Step(kToggle);  // then blue: success
  CHECK(r.terminated);
  CHECK(r.reward == 1.0 - 0.9 * (6.0 / 100.0));

  env.LoadState(s);
  env.Step(kLeft);
  env.Step(kLeft);
  env.Step(kToggle);      // red open
  r = env.Step(kToggle);  // red closed again
  CHECK(!r.terminated);
  env.Step(kRight);
  env.Step(kRight);
  r = env.Step(kToggle);  // blue with red closed: failure
  CHECK(r.terminated);
  CHECK(r.reward == 0.0);
}

TEST_CASE("GoTo targets are re-read only after a drop", "[env][minigrid]") {
  // The agent carries the tracked red ball; the verifier still believes it is at (4, 2).
  MiniGridState s = Parse(Task::kGoToRedBall, {"WWWWWWWWWWWWWW",  //
                                               "WW>>        WW",  //
                                               "WW          WW",  //
                                               "WWWWWWWWWWWWWW"});
  s.carrying = {kBall, kRed, 0, 1};
  s.goto_targets = {{4, 2}};
  MiniGridEnv env = Loaded(s);
  StepResult r = env.Step(kForward);  // (2, 1), facing (3, 1)
  CHECK(!r.terminated);
  r = env.Step(kForward);  // (3, 1), facing (4, 1)
  CHECK(!r.terminated);
  env.LoadState(s);
  env.Step(kForward);
  env.Step(kForward);
  env.Step(kForward);    // (4, 1) facing east
  r = env.Step(kRight);  // facing (4, 2): the stale target position succeeds
  CHECK(r.terminated);
  CHECK(r.reward > 0.0);

  // Dropping re-reads: the ball lands in front of the agent, which then faces it.
  env.LoadState(s);
  r = env.Step(kDrop);
  CHECK(env.CellAt(2, 1) == Cell{kBall, kRed, 0, 1});
  CHECK(r.terminated);
  CHECK(r.reward == 1.0 - 0.9 * (1.0 / 100.0));
}

TEST_CASE("GoTo succeeds after any action that leaves the agent facing a target",
          "[env][minigrid]") {
  MiniGridState s = Parse(Task::kGoToRedBall, {"WWWWWWWW",  //
                                               "WW  ARWW",  //
                                               "WW^^  WW",  //
                                               "WWWWWWWW"});
  s.goto_targets = {{2, 1}};
  MiniGridEnv env = Loaded(s);
  StepResult r = env.Step(kLeft);  // facing (0, 2): a wall
  CHECK(!r.terminated);
  r = env.Step(kRight);  // facing (1, 1): empty
  CHECK(!r.terminated);
  env.Step(kForward);    // (1, 1)
  r = env.Step(kRight);  // facing (2, 1): the red ball
  CHECK(r.terminated);
}

TEST_CASE("ExportState and LoadState round-trip and Clone is independent", "[env][minigrid]") {
  EnvParams p;
  p.name = "redball";
  MiniGridEnv env(p);
  env.Reset(11);
  core::Rng rng(3);
  for (int t = 0; t < 20 && !env.Done(); ++t) env.Step(static_cast<int>(rng.UniformInt(0, 6)));
  const MiniGridState s = env.ExportState();
  MiniGridEnv copy(p);
  copy.LoadState(s);
  CHECK(copy.Core().cells == env.Core().cells);
  CHECK(copy.Ascii() == env.Ascii());
  CHECK(copy.Mission() == env.Mission());
  CHECK(copy.StepCount() == env.StepCount());
  auto clone = env.Clone();
  if (!env.Done()) {
    clone->Step(kForward);
    clone->Step(kForward);
    CHECK(copy.Ascii() == env.Ascii());  // the original did not move
  }
}

TEST_CASE("LoadState refuses inconsistent states", "[env][minigrid]") {
  MiniGridState s = Parse(Task::kDoorKey, {"WWWWWW",  //
                                           "WW>>WW",  //
                                           "WWWWWW"});
  MiniGridEnv env = Loaded(s);
  MiniGridState bad = s;
  bad.agent_pos = {0, 0};  // on a wall
  CHECK_THROWS_AS(env.LoadState(bad), std::invalid_argument);
  bad = s;
  bad.At(1, 0) = Cell{kDoor, kRed, 3, 0};  // no door state 3
  CHECK_THROWS_AS(env.LoadState(bad), std::invalid_argument);
  bad = s;
  bad.width = 17;
  CHECK_THROWS_AS(env.LoadState(bad), std::invalid_argument);
  bad = s;
  bad.task = Task::kRedBlueDoors;  // without door positions
  CHECK_THROWS_AS(env.LoadState(bad), std::invalid_argument);
}

TEST_CASE("Ascii uses MiniGrid's notation and Symbolic reports doors", "[env][minigrid]") {
  MiniGridState s = Parse(Task::kDoorKey, {"WWWWWWWWWWWW",  //
                                           "WWKY  OB  WW",  //
                                           "WWVV  LYGGWW",  //
                                           "WWWWWWWWWWWW"});
  s.carrying = {kBall, kPurple, 0, 0};
  MiniGridEnv env = Loaded(s);
  CHECK(env.Ascii() ==
        "WGWGWGWGWGWG\n"
        "WGKY  __  WG\n"
        "WGVV  LYGGWG\n"
        "WGWGWGWGWGWG\n");
  const SymbolicState sym = env.Symbolic();
  CHECK(sym.x == 1);
  CHECK(sym.y == 2);
  CHECK(sym.dir == 1);
  CHECK(sym.carrying_type == kBall);
  CHECK(sym.carrying_colour == kPurple);
  CHECK(sym.num_doors == 2);
  CHECK(sym.door_states[0] == kOpen);
  CHECK(sym.door_states[1] == kLocked);
}

}  // namespace
}  // namespace mira::env
