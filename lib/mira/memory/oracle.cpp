#include "mira/memory/oracle.h"

#include <algorithm>

#include "mira/env/planner.h"
#include "mira/env/subgoal.h"
#include "mira/memory/graph_file.h"
#include "mira/memory/segments.h"

namespace mira::memory {
namespace {

// The plan's subgoal phases: [begin, end) runs of steps with one plan stage, in order.
std::vector<std::pair<size_t, size_t>> Phases(const std::vector<env::PlannedStep>& plan) {
  std::vector<std::pair<size_t, size_t>> out;
  size_t b = 0;
  while (b < plan.size()) {
    size_t r = b + 1;
    while (r < plan.size() && plan[r].subgoal.stage == plan[b].subgoal.stage) ++r;
    out.emplace_back(b, r);
    b = r;
  }
  return out;
}

}  // namespace

Graph OraclePrior(const env::EnvParams& params, const std::vector<uint64_t>& levels,
                  const OracleOptions& options) {
  Graph g;
  const auto e = env::MakeEnv(env::DeterministicParams(params));
  GoalNode goal;
  goal.id = "g0";
  goal.final_goal = true;
  for (uint64_t level : levels) {
    e->Reset(level);
    if (goal.text.empty()) {
      goal.text = env::SubgoalText(env::FinalSubgoal(*e));
      goal.tokens = SubgoalTokenSet(env::FinalSubgoal(*e));
      g.AddGoal(goal);
    }
    const std::vector<env::PlannedStep> plan = env::PlayPlan(*e, options.max_steps);
    // Replay to learn whether the plan succeeds (its last phase then serves the final goal).
    const auto check = e->Clone();
    double reward = 0.0;
    bool terminated = false;
    for (const auto& s : plan) {
      const env::StepResult r = check->Step(s.action);
      reward += r.reward;
      terminated = r.terminated;
    }
    const bool success = env::IsSuccess(terminated, reward);
    for (const auto& [b, r] : Phases(plan)) {
      const env::Subgoal& sub = plan[b].subgoal;
      const bool last = r == plan.size();
      const std::string zeta = last && success ? goal.id : g.EnsureSubgoal(sub);
      if (zeta != goal.id) {
        GoalNode updated = *g.FindGoal(goal.id);
        if (std::find(updated.subgoals.begin(), updated.subgoals.end(), zeta) ==
            updated.subgoals.end()) {
          updated.subgoals.push_back(zeta);
          g.AddGoal(std::move(updated));
        }
      }
      if (sub.stage >= options.from_stage) {
        Segment s;
        s.zeta = zeta;
        s.level = level;
        s.source = Source::kOfflineLlm;
        s.confidence = options.confidence;
        s.r_hat = kRHatUnknown;
        for (size_t k = b; k < r; ++k) s.steps.push_back({plan[k].state, plan[k].action});
        g.Insert(std::move(s));
      }
    }
  }
  PrepareGraph(g, params, "oracle prior");
  return g;
}

double EstimateOracleSegments(const env::EnvParams& params, const std::vector<uint64_t>& levels,
                              const OracleOptions& options, size_t sample) {
  const size_t n = std::min(sample, levels.size());
  if (n == 0) return 0.0;
  const auto e = env::MakeEnv(env::DeterministicParams(params));
  size_t segments = 0;
  for (size_t i = 0; i < n; ++i) {
    e->Reset(levels[i]);
    const std::vector<env::PlannedStep> plan = env::PlayPlan(*e, options.max_steps);
    for (const auto& [b, r] : Phases(plan)) {
      if (plan[b].subgoal.stage >= options.from_stage) ++segments;
    }
  }
  return static_cast<double>(segments) / static_cast<double>(n) *
         static_cast<double>(levels.size());
}

}  // namespace mira::memory
