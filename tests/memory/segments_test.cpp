// Segments against their level: r_hat, replaying and splitting segments.
#include "mira/memory/segments.h"

#include <fmt/format.h>

#include <catch2/catch.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mira/core/error.h"
#include "mira/env/minigrid.h"
#include "mira/env/planner.h"
#include "mira/env/subgoal.h"
#include "mira/memory/graph_file.h"
#include "mira/memory/oracle.h"

namespace mira::memory {
namespace {

TEST_CASE("SegmentReward is progress times efficiency", "[memory][segments]") {
  CHECK(SegmentReward(4, 0, 4) == 1.0);  // completes along a shortest path
  CHECK(SegmentReward(4, 0, 8) == 0.5);  // a detour of twice the length
  CHECK(SegmentReward(4, 2, 2) == 0.5);  // half-way along a shortest path
  CHECK(SegmentReward(4, 0, 2) == 1.0);  // shorter than d_start (cannot happen): capped at 1
  CHECK(SegmentReward(3, 1, 5) == Approx(2.0 / 3.0 * 3.0 / 5.0));
  CHECK(SegmentReward(1, 0, 1) == 1.0);
  CHECK(SegmentReward(10, 10, 4) == 0.0);  // no progress
  CHECK(SegmentReward(4, 6, 3) == 0.0);    // further away than it began: clamped to 0
  CHECK(SegmentReward(4, -1, 3) == 0.0);   // ends where the subgoal is unreachable
  CHECK(SegmentReward(0, 0, 3) == 0.0);    // already done at its start
  CHECK(SegmentReward(-1, 0, 3) == 0.0);   // starts where the subgoal is unreachable
  CHECK(SegmentReward(4, 0, 0) == 0.0);    // no actions
}

// A generated DoorKey level and its env.
env::EnvParams DoorKey(int size) {
  env::EnvParams p;
  p.name = "doorkey";
  p.size = size;
  return p;
}

// A DoorKey level whose plan walks to the door in at least two actions, opens it, then walks to
// the goal: the plan steps from "go to the door" on.
struct DoorPhases {
  uint64_t level = 0;
  std::vector<env::PlannedStep> steps;  // stages 2, 3, 4
};

DoorPhases FindDoorPhases(const env::EnvParams& params) {
  const auto e = env::MakeEnv(params);
  for (uint64_t level = 0; level < 100; ++level) {
    e->Reset(level);
    const std::vector<env::PlannedStep> plan = env::PlayPlan(*e, 1000);
    DoorPhases d;
    d.level = level;
    for (const env::PlannedStep& s : plan) {
      if (s.subgoal.stage >= 2) d.steps.push_back(s);
    }
    int go_to_door = 0;
    for (const env::PlannedStep& s : d.steps) go_to_door += s.subgoal.stage == 2 ? 1 : 0;
    if (go_to_door >= 2 && !d.steps.empty() && d.steps.front().subgoal.stage == 2) return d;
  }
  FAIL("no DoorKey level walks to the door");
  return {};
}

Segment SegmentOf(uint64_t level, const std::vector<env::PlannedStep>& steps) {
  Segment s;
  s.id = 1;
  s.zeta = "g0";
  s.level = level;
  s.r_hat = kRHatUnknown;
  s.source = Source::kOfflineLlm;
  for (const env::PlannedStep& p : steps) s.steps.push_back({p.state, p.action});
  return s;
}

TEST_CASE("ReplaySegment cuts a DoorKey segment into go-to-door, open-door and reach-goal",
          "[memory][segments]") {
  for (int size : {5, 8}) {
    const env::EnvParams params = DoorKey(size);
    const DoorPhases d = FindDoorPhases(params);
    INFO("size " << size << " level " << d.level);
    const Segment s = SegmentOf(d.level, d.steps);
    // It starts carrying the key.
    REQUIRE(s.steps.front().state.carrying_type == env::kKey);
    const std::vector<PhasePiece> pieces = ReplaySegment(s, params, "test: segment 1");
    REQUIRE(pieces.size() == 3);
    CHECK(pieces[0].subgoal.stage == 2);
    CHECK(pieces[0].subgoal.entity == env::Entity::kDoor);
    CHECK(pieces[0].subgoal.phase == env::Phase::kNavigate);
    CHECK(pieces[1].subgoal.stage == 3);
    CHECK(pieces[1].subgoal.phase == env::Phase::kToggle);
    CHECK(pieces[1].steps.size() == 1);
    CHECK(pieces[1].steps[0].action == env::kToggle);
    CHECK(pieces[2].subgoal.stage == 4);
    CHECK(pieces[2].subgoal.entity == env::Entity::kGoal);
    CHECK(pieces[2].subgoal.phase == env::Phase::kReach);
    size_t total = 0;
    for (const PhasePiece& p : pieces) {
      CHECK(p.completed);
      CHECK(p.r_hat == 1.0);  // shortest paths
      for (size_t k = 0; k < p.steps.size(); ++k) {
        CHECK(p.steps[k] == s.steps[total + k]);  // the replayed states are the plan's
      }
      total += p.steps.size();
    }
    CHECK(total == s.steps.size());
  }
}

TEST_CASE("a detour lowers the r_hat of its piece only", "[memory][segments]") {
  const env::EnvParams params = DoorKey(8);
  const DoorPhases d = FindDoorPhases(params);
  // A detour at the start of the go-to-door phase that stays in that phase: turns, or a step
  // back and forth.
  const std::vector<std::vector<int>> detours = {
      {env::kLeft, env::kRight},
      {env::kRight, env::kLeft},
      {env::kLeft, env::kLeft, env::kLeft, env::kLeft},
      {env::kRight, env::kRight, env::kRight, env::kRight}};
  const auto e = env::MakeEnv(params);
  bool tried = false;
  for (const std::vector<int>& detour : detours) {
    e->Reset(d.level);
    REQUIRE(e->PlaceAgent(d.steps.front().state) == "");
    std::vector<env::PlannedStep> steps;
    bool stays = true;
    for (int a : detour) {
      steps.push_back({e->Symbolic(), env::CurrentSubgoal(*e), a});
      e->Step(a);
      stays = stays && env::CurrentSubgoal(*e).stage == 2;
    }
    if (!stays || !(e->Symbolic() == d.steps.front().state)) continue;
    tried = true;
    steps.insert(steps.end(), d.steps.begin(), d.steps.end());
    const std::vector<PhasePiece> pieces =
        ReplaySegment(SegmentOf(d.level, steps), params, "test: segment 1");
    REQUIRE(pieces.size() == 3);
    int walk = 0;
    for (const env::PlannedStep& s : d.steps) walk += s.subgoal.stage == 2 ? 1 : 0;
    const int length = walk + static_cast<int>(detour.size());
    CHECK(pieces[0].steps.size() == static_cast<size_t>(length));
    CHECK(pieces[0].completed);
    CHECK(pieces[0].r_hat == Approx(static_cast<double>(walk) / length));
    CHECK(pieces[0].r_hat < 1.0);
    CHECK(pieces[1].r_hat == 1.0);
    CHECK(pieces[2].r_hat == 1.0);
  }
  CHECK(tried);
}

TEST_CASE("a segment that stops short of its subgoal scores its progress", "[memory][segments]") {
  const env::EnvParams params = DoorKey(8);
  const DoorPhases d = FindDoorPhases(params);
  std::vector<env::PlannedStep> walk;
  for (const env::PlannedStep& s : d.steps) {
    if (s.subgoal.stage == 2) walk.push_back(s);
  }
  const int full = static_cast<int>(walk.size());
  walk.pop_back();  // one action short of facing the door
  const std::vector<PhasePiece> pieces =
      ReplaySegment(SegmentOf(d.level, walk), params, "test: segment 1");
  REQUIRE(pieces.size() == 1);
  CHECK_FALSE(pieces[0].completed);
  CHECK(pieces[0].r_hat == Approx(1.0 - 1.0 / full));
}

TEST_CASE("a segment walking into lava scores 0", "[memory][segments]") {
  env::EnvParams params;
  params.name = "lavacrossing";
  const auto e = env::MakeEnv(params);
  for (uint64_t level = 0; level < 50; ++level) {
    e->Reset(level);
    const env::SymbolicState start = e->Symbolic();
    // Turn until lava is in front, if it ever is from the start cell.
    const auto& grid = static_cast<const env::MiniGridEnv&>(*e);
    Segment s;
    s.level = level;
    s.zeta = "g0";
    for (int turn = 0; turn < 4; ++turn) {
      const int dir = (start.dir + turn) & 3;
      const env::Pos p = grid.AgentPos();
      const env::Cell& front = grid.CellAt(p.x + env::kDirVec[dir].x, p.y + env::kDirVec[dir].y);
      if (front.type != env::kLava) continue;
      env::SymbolicState st = start;
      for (int k = 0; k < turn; ++k) {
        s.steps.push_back({st, env::kRight});
        st.dir = (st.dir + 1) & 3;
      }
      s.steps.push_back({st, env::kForward});
      break;
    }
    if (s.steps.empty()) continue;
    const std::vector<PhasePiece> pieces = ReplaySegment(s, params, "test: segment 1");
    REQUIRE(pieces.size() == 1);
    CHECK_FALSE(pieces[0].completed);
    CHECK(pieces[0].r_hat == 0.0);
    return;
  }
  WARN("no LavaCrossing level starts next to lava");
}

TEST_CASE("ReplaySegment refuses segments that do not replay", "[memory][segments]") {
  const env::EnvParams params = DoorKey(8);
  const DoorPhases d = FindDoorPhases(params);
  const auto error = [&](const Segment& s) -> std::string {
    try {
      ReplaySegment(s, params, "prior.json: segment 1");
    } catch (const core::RuntimeError& e) {
      return e.what();
    }
    return "";
  };
  Segment s = SegmentOf(d.level, d.steps);
  s.steps[2].state.x += 1;
  std::string msg = error(s);
  CHECK(msg.rfind("prior.json: segment 1, step 3: the actions lead to ", 0) == 0);
  CHECK_THAT(msg, Catch::Contains(fmt::format("the step says ({}, {})", s.steps[2].state.x,
                                              s.steps[2].state.y)));
  s = SegmentOf(d.level, d.steps);
  s.steps[1].state.dir = (s.steps[1].state.dir + 2) & 3;
  CHECK(error(s).rfind("prior.json: segment 1, step 2: the actions lead to ", 0) == 0);
  // Going on after the goal.
  s = SegmentOf(d.level, d.steps);
  s.steps.push_back(s.steps.back());
  msg = error(s);
  CHECK(msg.rfind(fmt::format("prior.json: segment 1, step {}: ", d.steps.size()), 0) == 0);
  CHECK_THAT(msg, Catch::Contains("success") && Catch::Contains("1 step(s) before"));
  // No level to replay on.
  s = SegmentOf(d.level, d.steps);
  s.level.reset();
  CHECK_THAT(error(s),
             Catch::StartsWith("prior.json: segment 1: ") && Catch::Contains("any level"));
  // A first state the level cannot hold.
  s = SegmentOf(d.level, d.steps);
  s.steps[0].state.x = 0;
  CHECK(error(s).rfind("prior.json: segment 1, step 1: ", 0) == 0);
}

TEST_CASE("PrepareGraph splits a multi-phase segment into one segment per phase",
          "[memory][segments]") {
  const env::EnvParams params = DoorKey(8);
  const DoorPhases d = FindDoorPhases(params);
  Graph g;
  GoalNode goal;
  goal.id = "g0";
  goal.text = "reach the goal";
  goal.tokens = ParseSubgoalTokens(goal.text);
  goal.final_goal = true;
  g.AddGoal(goal);
  Segment s = SegmentOf(d.level, d.steps);
  s.id = 5;
  s.confidence = 0.7;
  g.Insert(s);
  Segment any = SegmentOf(d.level, d.steps);
  any.id = 2;
  any.level.reset();
  any.r_hat = 0.4;
  g.Insert(any);
  g.SetNextId(6);
  PrepareGraph(g, params, "prior.json");

  REQUIRE(g.Segments().size() == 4);
  const Segment* last = g.FindSegment(5);
  REQUIRE(last != nullptr);
  CHECK(last->zeta == "g0");
  CHECK(last->r_hat == 1.0);
  CHECK(last->confidence == 0.7);
  CHECK(g.FindSegment(2)->r_hat == 0.4);  // any level: kept as given
  CHECK(g.FindSegment(2)->steps.size() == d.steps.size());
  // The earlier phases got new ids above the file's and subgoal nodes made from their text.
  const Segment* door = g.FindSegment(6);
  const Segment* open = g.FindSegment(7);
  REQUIRE(door != nullptr);
  REQUIRE(open != nullptr);
  CHECK(g.FindGoal(door->zeta)->text == "go to the door");
  CHECK(g.FindGoal(open->zeta)->text == "open the door");
  CHECK(g.FindGoal(door->zeta)->tokens == ParseSubgoalTokens("go to the door"));
  CHECK(door->r_hat == 1.0);
  CHECK(open->r_hat == 1.0);
  CHECK(door->confidence == 0.7);
  CHECK(door->level == std::optional<uint64_t>(d.level));
  CHECK(door->steps.size() + open->steps.size() + last->steps.size() == d.steps.size());
  CHECK(door->steps.front() == s.steps.front());
}

TEST_CASE("PrepareGraph accepts a shortest path of intended moves on slippery FrozenLake",
          "[memory][segments]") {
  // An offline prior for FrozenLake (the paper's: the LLM sees the map, not the slips) is a path
  // of intended moves. Checking it against the level must not depend on where the replay's own
  // slips happen to land.
  env::EnvParams params;
  params.name = "frozenlake";
  params.size = 8;
  params.slippery = true;
  env::EnvParams still = params;
  still.slippery = false;
  const auto e = env::MakeEnv(still);
  e->Reset(0);
  Graph g;
  GoalNode goal;
  goal.id = "g0";
  goal.text = "reach the goal";
  goal.tokens = ParseSubgoalTokens(goal.text);
  goal.final_goal = true;
  g.AddGoal(goal);
  for (uint64_t level : {0, 1, 2}) {
    Segment s;
    s.zeta = "g0";
    s.level = level;
    s.r_hat = kRHatUnknown;
    s.source = Source::kOfflineLlm;
    for (const env::PlannedStep& p : env::PlayPlan(*e, 100)) s.steps.push_back({p.state, p.action});
    REQUIRE(s.steps.size() == 14);
    g.Insert(s);
  }
  try {
    PrepareGraph(g, params, "lake.json");
  } catch (const std::exception& err) {
    FAIL("PrepareGraph refused the path: " << err.what());
  }
  REQUIRE(g.Segments().size() == 3);
  for (const Segment& s : g.Segments()) CHECK(s.steps.size() == 14);
}

TEST_CASE("AnchorToTargets re-expresses each phase relative to its target, and it transfers",
          "[memory][segments]") {
  env::EnvParams p;
  p.name = "doorkey";
  p.size = 8;
  p = env::ResolveParams(p);
  const std::vector<uint64_t> train = {0};
  Graph g = OraclePrior(p, train, OracleOptions{});
  REQUIRE(!g.Segments().empty());
  const Graph before = g;
  const int anchored = AnchorToTargets(g, p);
  CHECK(anchored == static_cast<int>(before.Segments().size()));
  const auto e = env::MakeEnv(p);
  for (size_t i = 0; i < g.Segments().size(); ++i) {
    const Segment& s = g.Segments()[i];
    const Segment& old = before.Segments()[i];
    INFO("segment " << s.id);
    CHECK(s.frame == Frame::kTarget);
    CHECK(s.level == old.level);  // its bucket: the level it was recorded on
    // The stage is the plan's at the segment's first state, and every cell moved by the
    // target's position.
    e->Reset(*old.level);
    REQUIRE(e->PlaceAgent(old.steps.front().state).empty());
    const env::Subgoal sub = env::CurrentSubgoal(*e);
    CHECK(s.anchor == sub.stage);
    REQUIRE(s.steps.size() == old.steps.size());
    for (size_t k = 0; k < s.steps.size(); ++k) {
      CHECK(s.steps[k].state.x == old.steps[k].state.x - sub.target.x);
      CHECK(s.steps[k].state.y == old.steps[k].state.y - sub.target.y);
      CHECK(s.steps[k].state.dir == old.steps[k].state.dir);
      CHECK(s.steps[k].action == old.steps[k].action);
    }
  }
  // Level-frame segments serve only their level; target-frame ones count the episodes, on any
  // level, that reach their stage.
  CHECK(g.ForLevel(0).empty());
  const Segment& first = g.Segments().front();
  g.CountEpisode(7, first.anchor);
  CHECK(g.ClockFor(first) == 1);
  if (first.anchor > 0) {
    g.CountEpisode(7, first.anchor - 1);
    CHECK(g.ClockFor(first) == 1);
  }
  // A drop has no target: nothing to anchor at.
  Segment drop;
  drop.steps.push_back({});
  env::Subgoal none;
  none.phase = env::Phase::kDrop;
  none.target = {-1, -1};
  CHECK_FALSE(AnchorSegment(drop, none));
  CHECK(drop.frame == Frame::kLevel);
}

// An agent phase of `length` steps on level 7 that starts `distance` steps from its subgoal.
AgentPhase PhaseOf(int distance, int length, bool final_goal) {
  AgentPhase p;
  p.level = 7;
  p.subgoal.stage = 1;
  p.subgoal.entity = env::Entity::kDoor;
  p.subgoal.colour = 4;
  p.subgoal.phase = env::Phase::kToggle;
  p.subgoal.target = {3, 2};
  p.final_goal = final_goal;
  p.distance = distance;
  for (int i = 0; i < length; ++i) p.steps.push_back({env::SymbolicState{}, 2});
  return p;
}

Graph WithFinalGoal() {
  Graph g;
  GoalNode goal;
  goal.id = "g0";
  goal.text = "get to the green goal square";
  goal.final_goal = true;
  g.AddGoal(goal);
  return g;
}

TEST_CASE("OfferAgentPhase offers a phase with its r_hat, for the final goal or its subgoal",
          "[memory][segments]") {
  AgentSegmentOptions o;
  o.frame = Frame::kLevel;
  Graph g = WithFinalGoal();
  REQUIRE(OfferAgentPhase(g, PhaseOf(4, 4, true), "g0", o));
  REQUIRE(g.Segments().size() == 1);
  const Segment& last = g.Segments()[0];
  CHECK(last.zeta == "g0");
  CHECK(last.level == std::optional<uint64_t>(7));
  CHECK(last.r_hat == 1.0);
  CHECK(last.confidence == 1.0);
  CHECK(last.source == Source::kAgent);
  CHECK(last.steps.size() == 4);

  // Not the last phase: it serves the subgoal node of its text, made when missing.
  REQUIRE(OfferAgentPhase(g, PhaseOf(4, 8, false), "g0", o));
  REQUIRE(g.Segments().size() == 2);
  const Segment& door = g.Segments()[1];
  CHECK(door.zeta != "g0");
  REQUIRE(g.FindGoal(door.zeta) != nullptr);
  CHECK(g.FindGoal(door.zeta)->text == env::SubgoalText(PhaseOf(4, 8, false).subgoal));
  CHECK(door.r_hat == 0.5);  // a detour of twice the shortest path
}

TEST_CASE("OfferAgentPhase leaves the graph alone below the minimum r_hat", "[memory][segments]") {
  AgentSegmentOptions o;
  o.frame = Frame::kLevel;
  o.min_r_hat = 0.5;
  Graph g = WithFinalGoal();
  CHECK_FALSE(OfferAgentPhase(g, PhaseOf(4, 10, false), "g0", o));  // r_hat 0.4
  CHECK(g.Segments().empty());
  CHECK(g.Goals().size() == 1);  // no subgoal node made for it either
  CHECK(g.Counters().added == 0);
}

TEST_CASE("OfferAgentPhase re-validates the best segment it followed closely enough",
          "[memory][segments]") {
  AgentSegmentOptions o;
  o.frame = Frame::kLevel;
  o.validate_fraction = 0.5;
  o.maintenance.delta_c = 0.1;
  Graph g = WithFinalGoal();
  Segment best;
  best.zeta = "g0";
  best.level = 7;
  best.r_hat = 1.0;
  best.confidence = 0.5;
  best.source = Source::kOfflineLlm;
  best.steps.push_back({env::SymbolicState{}, 2});
  g.Insert(best);
  const uint64_t id = g.Segments()[0].id;

  AgentPhase loose = PhaseOf(4, 4, true);
  loose.followed = {{id + 100, 0.9}, {id, 0.4}};  // another segment closely, the best loosely
  OfferAgentPhase(g, loose, "g0", o);
  CHECK(g.FindSegment(id)->confidence == 0.5);

  AgentPhase close = PhaseOf(4, 4, true);
  close.followed = {{id, 0.6}};
  OfferAgentPhase(g, close, "g0", o);
  CHECK(g.FindSegment(id)->confidence == Approx(0.6));
  CHECK(g.Counters().validated == 1);
}

}  // namespace
}  // namespace mira::memory
