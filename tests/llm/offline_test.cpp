// Offline guidance: a suggested segment replayed on its level (dropped or cut where the level
// says no), and an answer turned into goal, subgoal and segment nodes.
#include "mira/llm/offline.h"

#include <catch2/catch.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mira/env/frozenlake.h"
#include "mira/env/minigrid.h"
#include "mira/memory/graph_file.h"
#include "support/grid.h"

namespace mira::llm {
namespace {

using test::FindCell;

env::EnvParams Params(const std::string& name, int size) {
  env::EnvParams p;
  p.name = name;
  p.size = size;
  return p;
}

TEST_CASE("ReplaySuggestion keeps the steps up to the first impossible one", "[llm][offline]") {
  const env::EnvParams p = Params("doorkey", 5);
  env::MiniGridEnv e(p);
  for (uint64_t level = 0; level < 5; ++level) {
    INFO("level " << level);
    e.Reset(level);
    const env::SymbolicState start = e.Symbolic();
    int cut = 0;
    // A turn always turns; "done" changes nothing, so it and what follows are cut.
    const std::vector<memory::Step> steps = ReplaySuggestion(
        p, level, start, false, {env::kLeft, env::kDone, env::kLeft, env::kRight}, &cut);
    REQUIRE(steps.size() == 1);
    CHECK(cut == 3);
    CHECK(steps[0].action == env::kLeft);
    CHECK(steps[0].state.x == start.x);
    CHECK(steps[0].state.y == start.y);
    CHECK(steps[0].state.dir == start.dir);
    // The steps carry the start's doors and inventory (the level's own here: one locked door).
    CHECK(steps[0].state.num_doors == 1);
    CHECK(steps[0].state.door_states[0] == env::kLocked);
    // Two left turns face the other way; nothing is cut.
    cut = 0;
    const auto turns = ReplaySuggestion(p, level, start, false, {env::kLeft, env::kLeft}, &cut);
    REQUIRE(turns.size() == 2);
    CHECK(cut == 0);
    CHECK(turns[1].state.dir == ((start.dir + 3) & 3));
  }
}

TEST_CASE("ReplaySuggestion drops a start the level cannot have and opens a door stood in",
          "[llm][offline]") {
  const env::EnvParams p = Params("doorkey", 5);
  env::MiniGridEnv e(p);
  e.Reset(3);
  const env::SymbolicState start = e.Symbolic();
  int cut = 0;
  env::SymbolicState wall = start;
  wall.x = 0;  // the outer wall
  CHECK(ReplaySuggestion(p, 3, wall, false, {env::kLeft}, &cut).empty());
  CHECK(cut == 0);  // dropped, not cut
  env::SymbolicState carrying = start;
  carrying.carrying_type = env::kBall;  // DoorKey has no ball
  carrying.carrying_colour = env::kRed;
  CHECK(ReplaySuggestion(p, 3, carrying, false, {env::kLeft}, &cut).empty());

  // Standing in the doorway: with the level's doors, that door is opened for the segment.
  const std::optional<env::Pos> door = FindCell(e, env::kDoor);
  REQUIRE(door.has_value());
  env::SymbolicState in_door = start;
  in_door.x = door->x;
  in_door.y = door->y;
  const auto steps = ReplaySuggestion(p, 3, in_door, false, {env::kLeft}, &cut);
  REQUIRE(steps.size() == 1);
  CHECK(steps[0].state.door_states[0] == env::kOpen);
  // With the answer's own doors (a locked one), the agent cannot stand there.
  in_door.num_doors = 1;
  in_door.door_states[0] = env::kLocked;
  CHECK(ReplaySuggestion(p, 3, in_door, true, {env::kLeft}, &cut).empty());
}

TEST_CASE("ReplaySuggestion plays FrozenLake moves without slips and cuts a move off the map",
          "[llm][offline]") {
  const env::EnvParams p = Params("frozenlake", 4);  // slippery by default
  env::SymbolicState start;                          // (0, 0), the start
  for (uint64_t level = 0; level < 20; ++level) {
    int cut = 0;
    // Right, right along the top row (S F F F): every level and episode, as intended.
    const auto steps =
        ReplaySuggestion(p, level, start, false, {env::kLakeRight, env::kLakeRight}, &cut);
    REQUIRE(steps.size() == 2);
    CHECK(cut == 0);
    CHECK(steps[1].state.x == 1);
    CHECK(steps[1].state.y == 0);
    // Left from the corner moves nowhere: impossible, cut with what follows.
    CHECK(ReplaySuggestion(p, level, start, false, {env::kLakeLeft, env::kLakeDown}, &cut).empty());
    CHECK(cut == 2);
  }
}

TEST_CASE("AddAnswerToGraph adds the plan's subgoals once and in order and counts segments",
          "[llm][offline]") {
  const env::EnvParams p = Params("doorkey", 5);
  env::MiniGridEnv e(p);
  e.Reset(2);
  OfflineAnswer a;
  a.subgoals = {"pick up the key", "open the door", "grab the key", "get to the goal"};
  AnswerSegment good;
  good.subgoal = "pick up the key";
  good.start = e.Symbolic();
  good.actions = {env::kLeft, env::kLeft};
  AnswerSegment bad = good;
  bad.start.x = 0;  // in the wall
  a.segments = {good, bad};

  memory::Graph g;
  OfflineReport report;
  AddAnswerToGraph(a, p, 2, 0.75, g, report);
  CHECK(report.segments == 1);
  CHECK(report.segments_dropped == 1);
  CHECK(report.steps_cut == 0);
  // The final goal, and its subgoals: "grab the key" is "pick up the key" again (same tokens),
  // "get to the goal" is the final goal itself.
  const memory::GoalNode* goal = nullptr;
  for (const memory::GoalNode& n : g.Goals()) {
    if (n.final_goal) goal = &n;
  }
  REQUIRE(goal != nullptr);
  REQUIRE(goal->subgoals.size() == 2);
  CHECK(g.FindGoal(goal->subgoals[0])->tokens == memory::ParseSubgoalTokens("pick up the key"));
  CHECK(g.FindGoal(goal->subgoals[1])->tokens == memory::ParseSubgoalTokens("open the door"));
  REQUIRE(g.Segments().size() == 1);
  const memory::Segment& s = g.Segments()[0];
  CHECK(s.zeta == goal->subgoals[0]);
  CHECK(s.level == std::optional<uint64_t>(2));
  CHECK(s.source == memory::Source::kOfflineLlm);
  CHECK(s.confidence == 0.75);
  CHECK(s.r_hat == memory::kRHatUnknown);
  CHECK(s.steps.size() == 2);

  // A second answer for another level reuses the nodes.
  e.Reset(4);
  good.start = e.Symbolic();
  a.segments = {good};
  AddAnswerToGraph(a, p, 4, 1.0, g, report);
  CHECK(report.segments == 2);
  CHECK(g.Goals().size() == 3);
  CHECK(g.Segments().size() == 2);
}

}  // namespace
}  // namespace mira::llm
