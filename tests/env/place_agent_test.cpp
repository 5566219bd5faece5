// Env::PlaceAgent (putting a stored symbolic state into a simulator) and Env::DoorAt.
#include <catch2/catch.hpp>
#include <optional>
#include <string>

#include "mira/env/frozenlake.h"
#include "mira/env/minigrid.h"
#include "mira/env/subgoal.h"
#include "support/grid.h"

namespace mira::env {
namespace {

using test::FindCell;

EnvParams DoorKey(int size) {
  EnvParams p;
  p.name = "doorkey";
  p.size = size;
  return p;
}

TEST_CASE("PlaceAgent with a carried key takes the key off the grid", "[env][place]") {
  MiniGridEnv e(DoorKey(8));
  for (uint64_t level = 0; level < 5; ++level) {
    e.Reset(level);
    const std::optional<Pos> key = FindCell(e, kKey);
    REQUIRE(key.has_value());
    const uint8_t colour = e.CellAt(key->x, key->y).colour;
    SymbolicState s = e.Symbolic();
    s.carrying_type = kKey;
    s.carrying_colour = colour;
    s.num_doors = kLevelDoors;
    s.dir = (s.dir + 1) & 3;
    CHECK(e.PlaceAgent(s) == "");
    CHECK(e.Carrying().type == kKey);
    CHECK(e.Carrying().colour == colour);
    CHECK_FALSE(FindCell(e, kKey).has_value());
    CHECK(e.CellAt(key->x, key->y).type == kEmpty);
    CHECK(e.Direction() == s.dir);
    CHECK(e.StepCount() == 0);
    // The symbolic state reads back, with the level's doors.
    SymbolicState back = e.Symbolic();
    CHECK(back.x == s.x);
    CHECK(back.y == s.y);
    CHECK(back.carrying_type == kKey);
    CHECK(back.carrying_colour == colour);
    CHECK(back.num_doors == 1);
    CHECK(back.door_states[0] == kLocked);
    // Carrying the key, the plan is at the door.
    CHECK(CurrentSubgoal(e).stage >= 2);
  }
}

TEST_CASE("PlaceAgent sets door states and refuses what the level cannot hold", "[env][place]") {
  MiniGridEnv e(DoorKey(5));
  e.Reset(3);
  const SymbolicState start = e.Symbolic();
  const std::optional<Pos> door = FindCell(e, kDoor);
  REQUIRE(door.has_value());

  SymbolicState s = start;
  s.num_doors = 1;
  s.door_states[0] = kOpen;
  CHECK(e.PlaceAgent(s) == "");
  CHECK(e.CellAt(door->x, door->y).state == kOpen);
  CHECK(CurrentSubgoal(e).stage == 4);  // the door is open: go to the goal

  // The agent may stand in the open doorway, not in a closed one.
  s.x = door->x;
  s.y = door->y;
  CHECK(e.PlaceAgent(s) == "");
  CHECK(e.AgentPos() == *door);
  s.door_states[0] = kClosed;
  CHECK_THAT(e.PlaceAgent(s), Catch::Contains("door") && Catch::Contains("cannot stand"));

  s = start;
  s.num_doors = 3;
  CHECK_THAT(e.PlaceAgent(s), Catch::Contains("3 door(s)") && Catch::Contains("has 1"));
  s = start;
  s.x = 5;
  CHECK_THAT(e.PlaceAgent(s), Catch::Contains("outside the 5x5 level"));
  s = start;
  s.x = 0;
  CHECK_THAT(e.PlaceAgent(s), Catch::Contains("wall"));
  s = start;
  s.carrying_type = kBall;
  s.carrying_colour = kRed;
  CHECK_THAT(e.PlaceAgent(s), Catch::Contains("no red ball"));
}

TEST_CASE("PlaceAgent puts the FrozenLake agent on a frozen cell, never a hole or the goal",
          "[env][place]") {
  EnvParams p;
  p.name = "frozenlake";
  p.size = 4;
  FrozenLakeEnv lake(p);
  lake.Reset(0);
  SymbolicState s;
  s.x = 2;
  s.y = 0;  // 'F'
  CHECK(lake.PlaceAgent(s) == "");
  CHECK(lake.State() == 2);
  CHECK_FALSE(lake.Done());
  s.x = 1;
  s.y = 1;  // 'H'
  CHECK_THAT(lake.PlaceAgent(s), Catch::Contains("hole"));
  s.x = 3;
  s.y = 3;  // 'G'
  CHECK_THAT(lake.PlaceAgent(s), Catch::Contains("goal"));
  s.x = 4;
  s.y = 0;
  CHECK_THAT(lake.PlaceAgent(s), Catch::Contains("outside"));
}

TEST_CASE("DoorAt numbers doors in x-then-y order as SymbolicState's door states", "[env][place]") {
  EnvParams p;
  p.name = "redbluedoors";
  MiniGridEnv e(p);
  for (uint64_t level = 0; level < 5; ++level) {
    e.Reset(level);
    const GridCore& g = e.Core();
    const Pos red{GridCore::X(g.red_door), GridCore::Y(g.red_door)};
    const Pos blue{GridCore::X(g.blue_door), GridCore::Y(g.blue_door)};
    // The red door is in the left wall of the room, the blue one in the right: red comes first.
    CHECK(e.DoorAt(red.x, red.y) == 0);
    CHECK(e.DoorAt(blue.x, blue.y) == 1);
    CHECK(e.DoorAt(e.AgentPos().x, e.AgentPos().y) == -1);
    CHECK(e.DoorAt(0, 0) == -1);
  }
  EnvParams lake;
  lake.name = "frozenlake";
  CHECK(FrozenLakeEnv(lake).DoorAt(0, 0) == -1);
}

}  // namespace
}  // namespace mira::env
