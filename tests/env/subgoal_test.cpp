// Subgoal phases follow each task's plan, and distances are consistent shortest paths.
#include "mira/env/subgoal.h"

#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "env/env_test_util.h"
#include "mira/core/rng.h"
#include "mira/env/frozenlake.h"

namespace mira::env {
namespace {

using testing::Loaded;
using testing::Parse;

TEST_CASE("DoorKey phases run key, pick up, door, open, goal with their distances",
          "[env][subgoal]") {
  MiniGridEnv env = Loaded(Parse(Task::kDoorKey, {"WWWWWWWWWWWW",  //
                                                  "WW>>KYWW  WW",  //
                                                  "WW    LYGGWW",  //
                                                  "WWWWWWWWWWWW"}));
  Subgoal s = CurrentSubgoal(env);
  CHECK(s.stage == 1);
  CHECK(SubgoalText(s) == "pick up the key");
  CHECK(SubgoalTokens(s) == std::vector<std::string>{"key", "pickup"});
  CHECK(s.target == Pos{2, 1});
  CHECK(SubgoalDistance(env) == 0);

  env.Step(kLeft);  // facing the wall above
  s = CurrentSubgoal(env);
  CHECK(s.stage == 0);
  CHECK(SubgoalText(s) == "go to the key");
  CHECK(s.phase == Phase::kNavigate);
  CHECK(SubgoalDistance(env) == 1);
  env.Step(kRight);
  env.Step(kPickup);
  s = CurrentSubgoal(env);
  CHECK(s.stage == 2);
  CHECK(SubgoalText(s) == "go to the door");
  CHECK(SubgoalDistance(env) == 4);  // forward, right, forward, left: facing the door
  for (int a : {kForward, kRight, kForward}) {
    const int before = SubgoalDistance(env);
    env.Step(a);
    CHECK(SubgoalDistance(env) == before - 1);
  }
  env.Step(kLeft);
  s = CurrentSubgoal(env);
  CHECK(s.stage == 3);
  CHECK(SubgoalText(s) == "open the door");
  CHECK(SubgoalTokens(s) == std::vector<std::string>{"door", "toggle"});
  env.Step(kToggle);
  s = CurrentSubgoal(env);
  CHECK(s.stage == 4);
  CHECK(SubgoalText(s) == "reach the goal");
  CHECK(s.phase == Phase::kReach);
  CHECK(!s.face);
  CHECK(SubgoalDistance(env) == 2);
  env.Step(kToggle);  // closing the unlocked door sends the plan back to it
  CHECK(CurrentSubgoal(env).stage == 3);
}

TEST_CASE("Distracted DoorKey asks to drop a distractor that blocks the key", "[env][subgoal]") {
  MiniGridState state = Parse(Task::kDistractedDoorKey, {"WWWWWWWWWWWW",  //
                                                         "WW>>KYWW  WW",  //
                                                         "WW    LYGGWW",  //
                                                         "WWWWWWWWWWWW"});
  state.carrying = {kBall, kRed, 0, 0};
  MiniGridEnv env = Loaded(state);
  const Subgoal s = CurrentSubgoal(env);
  CHECK(s.stage == 0);
  CHECK(s.phase == Phase::kDrop);
  CHECK(SubgoalText(s) == "drop the red ball");
  CHECK(SubgoalTokens(s) == std::vector<std::string>{"ball", "red", "drop"});
}

TEST_CASE("RedBlueDoors phases go red door first, then blue", "[env][subgoal]") {
  MiniGridState state = Parse(Task::kRedBlueDoors, {"WWWWWWWWWW",  //
                                                    "WWDR>>DBWW",  //
                                                    "WWWWWWWWWW"});
  state.red_door_pos = {1, 1};
  state.blue_door_pos = {3, 1};
  MiniGridEnv env = Loaded(state);
  CHECK(SubgoalText(CurrentSubgoal(env)) == "go to the red door");
  CHECK(SubgoalTokens(CurrentSubgoal(env)) == std::vector<std::string>{"door", "red", "navigate"});
  CHECK(SubgoalDistance(env) == 2);  // two turns
  env.Step(kLeft);
  env.Step(kLeft);
  CHECK(SubgoalText(CurrentSubgoal(env)) == "open the red door");
  env.Step(kToggle);
  CHECK(CurrentSubgoal(env).stage == 2);
  CHECK(SubgoalText(CurrentSubgoal(env)) == "go to the blue door");
  env.Step(kRight);
  env.Step(kRight);
  CHECK(SubgoalText(CurrentSubgoal(env)) == "open the blue door");
  CHECK(CurrentSubgoal(env).stage == 3);
}

TEST_CASE("LavaCrossing distances walk around lava to the goal", "[env][subgoal]") {
  MiniGridEnv env = Loaded(Parse(Task::kLavaCrossing, {"WWWWWWWWWW",  //
                                                       "WW>>VR  WW",  //
                                                       "WW      WW",  //
                                                       "WWVRVRGGWW",  //
                                                       "WWWWWWWWWW"}));
  const Subgoal s = CurrentSubgoal(env);
  CHECK(SubgoalText(s) == "reach the goal");
  CHECK(s.target == Pos{3, 3});
  // right, forward, left, forward, forward, right, forward: around the lava, never onto it.
  CHECK(SubgoalDistance(env) == 7);
}

TEST_CASE("GoToRedBall distance is to facing any red ball", "[env][subgoal]") {
  MiniGridState state = Parse(Task::kGoToRedBall, {"WWWWWWWWWWWW",  //
                                                   "WW>>      WW",  //
                                                   "WW        WW",  //
                                                   "WW      ARWW",  //
                                                   "WWARBB    WW",  //
                                                   "WWWWWWWWWWWW"});
  state.goto_targets = {{4, 3}, {1, 4}};
  MiniGridEnv env = Loaded(state);
  const Subgoal s = CurrentSubgoal(env);
  CHECK(SubgoalText(s) == "reach the red ball");
  CHECK(SubgoalTokens(s) == std::vector<std::string>{"ball", "red", "reach"});
  CHECK(SubgoalDistance(env) == 3);  // right, forward, forward: facing the ball at (1, 4)
}

TEST_CASE("FrozenLake distance counts intended moves to the goal around holes", "[env][subgoal]") {
  for (int side : {4, 8}) {
    EnvParams p;
    p.name = "frozenlake";
    p.size = side;
    FrozenLakeEnv env(p);
    env.Reset(0);
    CHECK(SubgoalText(CurrentSubgoal(env)) == "reach the goal");
    CHECK(SubgoalDistance(env) == 2 * (side - 1));
    const DistanceField field = DistanceField::ForSubgoal(env, CurrentSubgoal(env));
    CHECK(field.At(side - 1, side - 1, 0) == 0);
    CHECK(field.At(1, 1, 0) == (side == 4 ? DistanceField::kUnreachable : 12));  // 4x4: a hole
  }
}

TEST_CASE("distance fields are consistent shortest paths on generated levels", "[env][subgoal]") {
  // Bellman check: from every reachable pose with d > 0 one of left, right, forward reaches a
  // pose with d - 1, and none reaches a pose with less.
  for (const char* name :
       {"doorkey", "lavacrossing", "redbluedoors", "redball", "distracted_doorkey"}) {
    EnvParams p;
    p.name = name;
    MiniGridEnv env(p);
    for (uint64_t level = 0; level < 10; ++level) {
      env.Reset(level);
      const GridCore& g = env.Core();
      const DistanceField field = DistanceField::ForSubgoal(env, CurrentSubgoal(env));
      CHECK(field.At(env.Symbolic()) != DistanceField::kUnreachable);
      for (int x = 0; x < g.width; ++x) {
        for (int y = 0; y < g.height; ++y) {
          for (int dir = 0; dir < 4; ++dir) {
            const int d = field.At(x, y, dir);
            if (d <= 0) continue;
            int best = 1 << 20;
            auto consider = [&](int nx, int ny, int nd) {
              const int n = field.At(nx, ny, nd);
              if (n != DistanceField::kUnreachable) best = std::min(best, n);
            };
            consider(x, y, (dir + 3) & 3);
            consider(x, y, (dir + 1) & 3);
            const int fx = x + kDirVec[dir].x;
            const int fy = y + kDirVec[dir].y;
            const Cell& front = g.At(fx, fy);
            if (front.type == kEmpty || front.type == kGoal ||
                (front.type == kDoor && front.state == kOpen)) {
              consider(fx, fy, dir);
            }
            INFO(name << " level " << level << " pose " << x << "," << y << "," << dir);
            REQUIRE(best == d - 1);
          }
        }
      }
    }
  }
}

}  // namespace
}  // namespace mira::env
