// The env's shortest plans (PlanSubgoal, PlayPlan) and the oracle prior graphs built from them.
#include "mira/env/planner.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "env/env_test_util.h"
#include "mira/core/rng.h"
#include "mira/env/frozenlake.h"
#include "mira/env/minigrid.h"
#include "mira/env/subgoal.h"
#include "mira/memory/graph_file.h"
#include "mira/memory/oracle.h"
#include "mira/memory/segments.h"

namespace mira::env {
namespace {

EnvParams Params(const char* name, int size = 0, bool slippery = true) {
  EnvParams p;
  p.name = name;
  p.size = size;
  p.slippery = slippery;
  return p;
}

// The envs whose plans must solve every level.
std::vector<EnvParams> SolvableEnvs() {
  return {Params("doorkey", 5),          Params("doorkey", 8), Params("lavacrossing"),
          Params("redbluedoors"),        Params("redball"),    Params("frozenlake", 4, false),
          Params("frozenlake", 8, false)};
}

std::string Describe(const EnvParams& p) {
  return p.name + (p.size ? " size " + std::to_string(p.size) : "");
}

// Calls `visit(env)` on every state of random walks (and of the plan) on the first levels.
template <typename Visit>
void ForWalkStates(const EnvParams& params, int levels, int steps, Visit visit) {
  const auto e = MakeEnv(params);
  core::Rng rng(core::DeriveSeed(11, params.name, static_cast<uint64_t>(params.size)));
  for (uint64_t level = 0; level < static_cast<uint64_t>(levels); ++level) {
    e->Reset(level);
    for (int t = 0; t < steps && !e->Done(); ++t) {
      visit(*e, level);
      e->Step(static_cast<int>(rng.UniformInt(0, e->NumActions())));
    }
    e->Reset(level);
    while (!e->Done()) {
      visit(*e, level);
      const std::vector<int> plan = PlanSubgoal(*e);
      if (plan.empty()) break;
      e->Step(plan.front());
    }
  }
}

TEST_CASE("PlanSubgoal takes exactly PhaseCompletionDistance actions", "[env][planner]") {
  std::vector<EnvParams> envs = SolvableEnvs();
  envs.push_back(Params("distracted_doorkey"));
  envs.push_back(Params("lavacrossing", 11));
  envs.push_back(Params("redbluedoors", 8));
  for (const EnvParams& params : envs) {
    int reachable = 0;
    ForWalkStates(params, 8, 300, [&](const Env& e, uint64_t level) {
      const Subgoal sub = CurrentSubgoal(e);
      const std::vector<int> plan = PlanSubgoal(e);
      const int d = PhaseCompletionDistance(e, sub);
      INFO(Describe(params) << " level " << level << " step " << e.StepCount() << " subgoal "
                            << SubgoalText(sub) << "\n"
                            << e.Ascii());
      if (d == DistanceField::kUnreachable) {
        CHECK(plan.empty());
      } else {
        ++reachable;
        CHECK(static_cast<int>(plan.size()) == d);
      }
    });
    INFO(Describe(params));
    CHECK(reachable > 100);
  }
}

// Playing PlanSubgoal from `e` completes its current subgoal (the env's subgoal changes, or the
// episode ends with success) with the plan's last action, and not before. Returns "" or what went
// wrong.
std::string PlanCompletes(const Env& e) {
  const std::vector<int> plan = PlanSubgoal(e);
  if (plan.empty()) return "";
  // A subgoal is done when the plan's subgoal changes (a drop leaves stage 0 at stage 0).
  const Subgoal before = CurrentSubgoal(e);
  const auto copy = e.Clone();
  for (size_t k = 0; k < plan.size(); ++k) {
    const StepResult r = copy->Step(plan[k]);
    if (r.truncated && !r.terminated) return "";  // the step limit came first: nothing to judge
    const bool last = k + 1 == plan.size();
    const bool success = r.terminated && r.reward > 0;
    const bool advanced = !copy->Done() && !(CurrentSubgoal(*copy) == before);
    if (!last && (copy->Done() || advanced)) {
      return "the subgoal ended after action " + std::to_string(k + 1) + " of " +
             std::to_string(plan.size());
    }
    if (last && !(success || advanced)) {
      return "the plan of " + std::to_string(plan.size()) + " action(s) did not complete '" +
             SubgoalText(CurrentSubgoal(e)) + "' (now '" + SubgoalText(CurrentSubgoal(*copy)) +
             "', done " + std::to_string(copy->Done()) + ")";
    }
  }
  return "";
}

TEST_CASE("playing PlanSubgoal completes the current subgoal with its last action",
          "[env][planner]") {
  for (const EnvParams& params : SolvableEnvs()) {
    ForWalkStates(params, 8, 300, [&](const Env& e, uint64_t level) {
      INFO(Describe(params) << " level " << level << " step " << e.StepCount() << "\n"
                            << e.Ascii());
      CHECK(PlanCompletes(e) == "");
    });
  }
}

TEST_CASE("playing PlanSubgoal completes the current subgoal in Distracted DoorKey",
          "[env][planner]") {
  ForWalkStates(Params("distracted_doorkey"), 8, 300, [&](const Env& e, uint64_t level) {
    INFO("distracted_doorkey level " << level << " step " << e.StepCount() << "\n" << e.Ascii());
    CHECK(PlanCompletes(e) == "");
  });
}

TEST_CASE("the plan to drop a distractor while facing a wall turns to free space first",
          "[env][planner]") {
  // Holding a ball that keeps the key from being picked up, facing the wall: a drop there does
  // nothing in MiniGrid (the cell in front must be empty).
  MiniGridState s = testing::Parse(Task::kDistractedDoorKey, {"WWWWWWWWWWWW",  //
                                                              "WW  KYWW  WW",  //
                                                              "WW^^  LYGGWW",  //
                                                              "WWWWWWWWWWWW"});
  s.carrying = {kBall, kRed, 0, 0};
  MiniGridEnv e = testing::Loaded(s);
  // The agent at (1, 2) faces north, onto the empty cell (1, 1): one drop does it.
  REQUIRE(CurrentSubgoal(e).phase == Phase::kDrop);
  CHECK(PlanCompletes(e) == "");
  // Facing west, onto the wall: a turn is needed first.
  s.agent_dir = 2;
  e.LoadState(s);
  REQUIRE(CurrentSubgoal(e).phase == Phase::kDrop);
  CHECK(PhaseCompletionDistance(e, CurrentSubgoal(e)) == 2);
  CHECK(PlanCompletes(e) == "");
  // The whole task is still solved from there.
  const std::vector<PlannedStep> plan = PlayPlan(e, 200);
  auto copy = e.Clone();
  StepResult r;
  for (const PlannedStep& p : plan) r = copy->Step(p.action);
  CHECK(copy->Done());
  CHECK(r.reward > 0);
}

TEST_CASE("PlanSubgoal turns left on a tie and then does the subgoal's action", "[env][planner]") {
  // The red door is behind the agent: two left turns or two right turns.
  MiniGridState s = testing::Parse(Task::kRedBlueDoors, {"WWWWWWWWWW",  //
                                                         "WWDR>>DBWW",  //
                                                         "WWWWWWWWWW"});
  s.red_door_pos = {1, 1};
  s.blue_door_pos = {3, 1};
  MiniGridEnv e = testing::Loaded(s);
  CHECK(PlanSubgoal(e) == std::vector<int>{kLeft, kLeft});
  e.Step(kLeft);
  e.Step(kLeft);
  CHECK(PlanSubgoal(e) == std::vector<int>{kToggle});
  // DoorKey facing the key: pick it up.
  MiniGridEnv d = testing::Loaded(testing::Parse(Task::kDoorKey, {"WWWWWWWWWWWW",  //
                                                                  "WW>>KYWW  WW",  //
                                                                  "WW    LYGGWW",  //
                                                                  "WWWWWWWWWWWW"}));
  CHECK(PlanSubgoal(d) == std::vector<int>{kPickup});
  // FrozenLake from the start: left is off the map, down comes before right.
  FrozenLakeEnv lake(Params("frozenlake", 8, false));
  lake.Reset(0);
  const std::vector<int> plan = PlanSubgoal(lake);
  REQUIRE(plan.size() == 14);
  CHECK(plan.front() == kLakeDown);
}

TEST_CASE("PlayPlan solves every level of the solvable envs", "[env][planner]") {
  for (const EnvParams& params : SolvableEnvs()) {
    const auto e = MakeEnv(params);
    for (uint64_t level = 0; level < 40; ++level) {
      INFO(Describe(params) << " level " << level);
      e->Reset(level);
      const SymbolicState start = e->Symbolic();
      const std::vector<PlannedStep> plan = PlayPlan(*e, 1000);
      CHECK(e->Symbolic() == start);  // played on a copy
      CHECK(e->StepCount() == 0);
      REQUIRE_FALSE(plan.empty());
      CHECK(static_cast<int>(plan.size()) <= e->MaxSteps());
      // Replaying the actions passes through the recorded states and subgoals and succeeds.
      const auto replay = e->Clone();
      StepResult r;
      int last_stage = -1;
      for (size_t k = 0; k < plan.size(); ++k) {
        INFO("step " << k);
        REQUIRE_FALSE(replay->Done());
        CHECK(plan[k].state == replay->Symbolic());
        CHECK(plan[k].subgoal == CurrentSubgoal(*replay));
        CHECK(plan[k].subgoal.stage >= last_stage);  // the plan only moves forward
        last_stage = plan[k].subgoal.stage;
        r = replay->Step(plan[k].action);
      }
      CHECK(replay->Done());
      CHECK(r.terminated);
      CHECK(r.reward > 0);
      CHECK(plan.back().subgoal.stage == FinalSubgoal(*e).stage);
    }
  }
}

TEST_CASE("PlayPlan stops at max_steps", "[env][planner]") {
  const auto e = MakeEnv(Params("doorkey", 8));
  e->Reset(0);
  const size_t full = PlayPlan(*e, 1000).size();
  REQUIRE(full > 3);
  CHECK(PlayPlan(*e, 3).size() == 3);
  CHECK(PlayPlan(*e, 0).empty());
  CHECK(PlayPlan(*e, static_cast<int>(full) + 5).size() == full);
}

TEST_CASE("PlayPlan on slippery FrozenLake replans after slips and ends the episode",
          "[env][planner]") {
  const auto e = MakeEnv(Params("frozenlake", 8, true));
  int successes = 0;
  for (uint64_t level = 0; level < 30; ++level) {
    e->Reset(level);
    const std::vector<PlannedStep> plan = PlayPlan(*e, 1000);
    // A copy replays the same slips.
    const auto replay = e->Clone();
    StepResult r;
    for (const PlannedStep& p : plan) {
      REQUIRE_FALSE(replay->Done());
      CHECK(p.state == replay->Symbolic());
      r = replay->Step(p.action);
    }
    CHECK(replay->Done());
    successes += r.reward > 0 ? 1 : 0;
  }
  CHECK(successes > 0);
}

TEST_CASE("OraclePrior segments replay as single phases with r_hat 1", "[env][planner]") {
  const std::vector<uint64_t> levels = {0, 1, 2, 3, 4, 5, 6, 7};
  for (const EnvParams& params : SolvableEnvs()) {
    INFO(Describe(params));
    memory::OracleOptions options;
    options.confidence = 0.8;
    const memory::Graph g = memory::OraclePrior(params, levels, options);
    // The final goal and its plan.
    const memory::GoalNode* goal = g.FindGoal("g0");
    REQUIRE(goal != nullptr);
    CHECK(goal->final_goal);
    const auto probe = MakeEnv(params);
    probe->Reset(0);
    CHECK(goal->text == SubgoalText(FinalSubgoal(*probe)));
    for (const std::string& k : goal->subgoals) CHECK(g.FindGoal(k) != nullptr);
    // Per level: one segment per plan phase, the last serving the final goal.
    std::map<uint64_t, int> per_level;
    std::map<uint64_t, int> final_per_level;
    for (const memory::Segment& s : g.Segments()) {
      INFO("segment " << s.id << " level " << (s.level ? std::to_string(*s.level) : "any"));
      REQUIRE(s.level.has_value());
      CHECK(std::find(levels.begin(), levels.end(), *s.level) != levels.end());
      CHECK(s.r_hat == 1.0);
      CHECK(s.confidence == 0.8);
      CHECK(s.source == memory::Source::kOfflineLlm);
      REQUIRE(g.FindGoal(s.zeta) != nullptr);
      const std::vector<memory::PhasePiece> pieces = memory::ReplaySegment(s, params, "oracle");
      REQUIRE(pieces.size() == 1);
      CHECK(pieces[0].completed);
      CHECK(pieces[0].r_hat == 1.0);
      CHECK(pieces[0].steps == s.steps);
      if (s.zeta == "g0") {
        ++final_per_level[*s.level];
      } else {
        CHECK(g.FindGoal(s.zeta)->tokens == memory::SubgoalTokenSet(pieces[0].subgoal));
      }
      ++per_level[*s.level];
    }
    for (uint64_t level : levels) {
      INFO("level " << level);
      probe->Reset(level);
      std::vector<int> stages;
      for (const PlannedStep& p : PlayPlan(*probe, 1000)) {
        if (stages.empty() || stages.back() != p.subgoal.stage) stages.push_back(p.subgoal.stage);
      }
      CHECK(per_level[level] == static_cast<int>(stages.size()));
      CHECK(final_per_level[level] == 1);
    }
  }
}

TEST_CASE("OraclePrior from_stage leaves out the earlier phases", "[env][planner]") {
  const EnvParams params = Params("doorkey", 8);
  memory::OracleOptions options;
  options.from_stage = 2;
  const memory::Graph g = memory::OraclePrior(params, {0, 1, 2, 3, 4, 5}, options);
  REQUIRE_FALSE(g.Segments().empty());
  for (const memory::Segment& s : g.Segments()) {
    const std::vector<memory::PhasePiece> pieces = memory::ReplaySegment(s, params, "oracle");
    REQUIRE(pieces.size() == 1);
    CHECK(pieces[0].subgoal.stage >= 2);
    CHECK(s.steps.front().state.carrying_type == kKey);
  }
  // The final goal still lists every subgoal of the plan.
  CHECK(g.FindGoal("g0")->subgoals.size() == 4);
}

TEST_CASE("OraclePrior on slippery FrozenLake builds a graph for several levels",
          "[env][planner]") {
  // The paper's FrozenLake is slippery; the plan replans after each slip, so its segments are
  // where the agent really went. Building the prior must not fail on the levels after the first.
  const EnvParams params = Params("frozenlake", 8, true);
  memory::Graph g;
  try {
    g = memory::OraclePrior(params, {0, 1, 2, 3}, {});
  } catch (const std::exception& e) {
    FAIL("OraclePrior threw: " << e.what());
  }
  std::set<uint64_t> levels;
  for (const memory::Segment& s : g.Segments()) levels.insert(*s.level);
  CHECK(levels == std::set<uint64_t>{0, 1, 2, 3});
}

}  // namespace
}  // namespace mira::env
