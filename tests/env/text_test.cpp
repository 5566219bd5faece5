// Text renderings of levels and views for prompts.
#include "mira/env/text.h"

#include <catch2/catch.hpp>
#include <string>

#include "env/env_test_util.h"
#include "mira/env/frozenlake.h"

namespace mira::env {
namespace {

using testing::Loaded;
using testing::Parse;

TEST_CASE("a MiniGrid level is described in words with coordinates", "[env][text]") {
  MiniGridState state = Parse(Task::kDoorKey, {"WWWWWWWWWWWW",  //
                                               "WWKYWW    WW",  //
                                               "WW  WW    WW",  //
                                               "WW<<LY  GGWW",  //
                                               "WWWWWWWWWWWW"});
  state.mission = "use the key to open the door and then get to the goal";
  const MiniGridEnv env = Loaded(state);
  CHECK(DescribeLevel(env) ==
        "Mission: use the key to open the door and then get to the goal.\n"
        "The grid has 6 columns and 5 rows; a cell is (x, y) with x the column from the left and "
        "y the row from the top, both from 0; east is +x and south is +y. The outer border is "
        "wall.\n"
        "Inner walls: column 2, rows 1-2.\n"
        "Objects: a yellow key at (1, 1); a locked yellow door at (2, 3); the green goal at "
        "(4, 3).\n"
        "The agent is at (1, 3), facing west, carrying nothing.\n");
}

TEST_CASE("the agent's view is described relative to the agent", "[env][text]") {
  MiniGridState state = Parse(Task::kDoorKey, {"WWWWWWWWWWWW",  //
                                               "WWKY      WW",  //
                                               "WW  ABWW  WW",  //
                                               "WW^^  LYGGWW",  //
                                               "WWWWWWWWWWWW"});
  state.carrying = {kBox, kGreen, 0, 0};
  const MiniGridEnv env = Loaded(state);
  CHECK(DescribeView(env) ==
        "You face north and carry a green box.\n"
        "Directly ahead: an empty cell.\n"
        "You see: a locked yellow door 2 steps to the right; a blue ball 1 step ahead and 1 to "
        "the right; a yellow key 2 steps ahead.\n"
        "Walls: directly to the left; 3 steps ahead.\n");
}

TEST_CASE("FrozenLake is described with its map, holes and actions", "[env][text]") {
  EnvParams p;
  p.name = "frozenlake";
  p.size = 4;
  FrozenLakeEnv env(p);
  env.Reset(0);
  const std::string level = DescribeLevel(env);
  CHECK_THAT(level, Catch::Contains("  SFFF\n  FHFH\n  FFFH\n  HFFG\n"));
  CHECK_THAT(level, Catch::Contains("Holes at states: 5 (row 1, column 1), 7 (row 1, column 3), "
                                    "11 (row 2, column 3), 12 (row 3, column 0)."));
  CHECK_THAT(level, Catch::Contains("Goal: state 15."));
  CHECK_THAT(level, Catch::Contains("Actions: 0 left, 1 down, 2 right, 3 up"));
  CHECK(DescribeView(env) ==
        "You are at state 0 (row 0, column 0), on the start.\n"
        "Left: the edge of the map.\n"
        "Down: frozen ice (state 4).\n"
        "Right: frozen ice (state 1).\n"
        "Up: the edge of the map.\n");
}

TEST_CASE("every env can be described at every step of random play", "[env][text]") {
  for (const EnvDescription& d : ListEnvs()) {
    EnvParams p;
    p.name = d.name;
    auto env = MakeEnv(p);
    for (uint64_t level = 0; level < 3; ++level) {
      env->Reset(level);
      for (int t = 0; t < 30 && !env->Done(); ++t) {
        CHECK(!DescribeLevel(*env).empty());
        CHECK(!DescribeView(*env).empty());
        env->Step(t % env->NumActions());
      }
    }
    if (d.name != "frozenlake") {
      CHECK_THAT(DescribeLevel(*env), Catch::StartsWith("Mission: " + env->Mission()));
    }
  }
}

}  // namespace
}  // namespace mira::env
