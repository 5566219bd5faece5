#include "mira/memory/oracle.h"

#include <algorithm>

#include "mira/env/planner.h"
#include "mira/env/subgoal.h"
#include "mira/memory/graph_file.h"
#include "mira/memory/segments.h"

namespace mira::memory {

Graph OraclePrior(const env::EnvParams& params, const std::vector<uint64_t>& levels,
                  const OracleOptions& options) {
  Graph g;
  const auto e = env::MakeEnv(ReplayParams(params));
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
    const bool success = terminated && reward > 0.0;
    size_t b = 0;
    while (b < plan.size()) {
      size_t r = b + 1;
      while (r < plan.size() && plan[r].subgoal.stage == plan[b].subgoal.stage) ++r;
      const env::Subgoal& sub = plan[b].subgoal;
      const bool last = r == plan.size();
      const std::string zeta =
          last && success ? goal.id : g.EnsureSubgoal(env::SubgoalText(sub));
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
      b = r;
    }
  }
  PrepareGraph(g, params, "oracle prior");
  return g;
}

}  // namespace mira::memory
