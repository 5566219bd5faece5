#include "mira/llm/online.h"

#include <fmt/format.h>

#include "mira/env/subgoal.h"
#include "mira/env/text.h"
#include "mira/llm/offline.h"
#include "mira/memory/graph_file.h"
#include "mira/memory/segments.h"

namespace mira::llm {

std::string DescribeViews(const env::EnvParams& params, uint64_t level,
                          std::span<const env::SymbolicState> states) {
  const auto e = env::MakeEnv(memory::ReplayParams(params));
  std::string out;
  for (size_t i = 0; i < states.size(); ++i) {
    e->Reset(level);
    if (!memory::PlaceState(*e, states[i]).empty()) continue;
    out += fmt::format("View {} of {}:\n{}\n", i + 1, states.size(), env::DescribeView(*e));
  }
  return out;
}

int GraftPlan(const OnlineAnswer& plan, const env::EnvParams& params, uint64_t level,
              const env::SymbolicState& anchor, double confidence, memory::Graph& graph,
              const memory::MaintenanceOptions& maintenance) {
  if (plan.kind != OnlineAnswer::Kind::kPlan) return 0;
  int cut = 0;
  std::vector<memory::Step> steps =
      ReplaySuggestion(params, level, anchor, /*doors_given=*/true, plan.actions, &cut);
  if (steps.empty()) return 0;
  // Cut into subgoal phases with r̂ on a scratch graph that shares the subgoal nodes.
  memory::Graph scratch;
  for (const memory::GoalNode& g : graph.Goals()) scratch.AddGoal(g);
  memory::Segment s;
  s.level = level;
  s.source = memory::Source::kOnlineLlm;
  s.confidence = confidence;
  s.r_hat = memory::kRHatUnknown;
  const auto e = env::MakeEnv(memory::ReplayParams(params));
  e->Reset(level);
  memory::PlaceState(*e, anchor);
  s.zeta = scratch.EnsureSubgoal(plan.subgoal.empty() ? env::SubgoalText(env::CurrentSubgoal(*e))
                                                      : plan.subgoal);
  s.steps = std::move(steps);
  scratch.Insert(std::move(s));
  memory::PrepareGraph(scratch, params, "online plan");
  for (const memory::GoalNode& g : scratch.Goals()) {
    if (!graph.FindGoal(g.id)) graph.AddGoal(g);
  }
  int offered = 0;
  for (const memory::Segment& piece : scratch.Segments()) {
    graph.Offer(piece, false, maintenance);
    ++offered;
  }
  return offered;
}

}  // namespace mira::llm
