#include "mira/llm/online.h"

#include <fmt/format.h>

#include <algorithm>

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

bool TriggerOnEpisode(TriggerState& state, const TriggerOptions& options, const EpisodeSummary& e,
                      bool may_ask) {
  ++state.since_query;
  bool due = false;
  if (options.per_stage) {
    if (e.success) {
      state.stage_streaks.clear();  // every stage it passed was done
    } else if (e.stage_zero) {
      due = ++state.stage_streaks[e.last_stage] >= options.streak;
    } else {
      state.stage_streaks.erase(e.last_stage);
    }
  } else {
    state.zero_streak = e.episode_zero ? state.zero_streak + 1 : 0;
    due = state.zero_streak >= options.streak;
  }
  if (!due || !may_ask || state.since_query < options.cooldown) return false;
  state.since_query = 0;
  if (options.per_stage) {
    state.stage_streaks.erase(e.last_stage);
  } else {
    state.zero_streak = 0;
  }
  return true;
}

bool TargetInView(const env::SymbolicState& s, env::Pos target, bool has_direction) {
  if (!has_direction) return true;
  const int dx = target.x - s.x, dy = target.y - s.y;
  int ahead = 0, right = 0;
  switch (s.dir & 3) {
    case 0: ahead = dx, right = dy; break;
    case 1: ahead = dy, right = -dx; break;
    case 2: ahead = -dx, right = -dy; break;
    default: ahead = -dy, right = dx; break;
  }
  return ahead >= 0 && ahead < env::kViewSize && right >= -env::kViewSize / 2 &&
         right <= env::kViewSize / 2 && (ahead != 0 || right != 0);
}

std::vector<int> ViewsOfTarget(std::span<const env::SymbolicState> states, env::Pos target,
                               bool has_direction, int max_views) {
  std::vector<int> seen;
  for (int i = static_cast<int>(states.size()) - 1; i >= 0 && static_cast<int>(seen.size()) < max_views;
       --i) {
    if (target.x >= 0 && TargetInView(states[i], target, has_direction)) seen.push_back(i);
  }
  if (seen.empty()) {
    for (int i = static_cast<int>(states.size()) - 1;
         i >= 0 && static_cast<int>(seen.size()) < max_views; --i) {
      seen.push_back(i);
    }
  }
  std::reverse(seen.begin(), seen.end());
  return seen;
}

int GraftPlan(const OnlineAnswer& plan, const env::EnvParams& params, uint64_t level,
              const env::SymbolicState& start, double confidence, memory::Graph& graph,
              memory::Frame frame) {
  if (plan.kind != OnlineAnswer::Kind::kPlan) return 0;
  int cut = 0;
  std::vector<memory::Step> steps =
      ReplaySuggestion(params, level, start, /*doors_given=*/true, plan.actions, &cut);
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
  memory::PlaceState(*e, start);
  s.zeta = scratch.EnsureSubgoal(plan.subgoal.empty() ? env::SubgoalText(env::CurrentSubgoal(*e))
                                                      : plan.subgoal);
  s.steps = std::move(steps);
  scratch.Insert(std::move(s));
  memory::PrepareGraph(scratch, params, "online plan");
  if (frame == memory::Frame::kTarget) memory::AnchorToTargets(scratch, params);
  for (const memory::GoalNode& g : scratch.Goals()) {
    if (!graph.FindGoal(g.id)) graph.AddGoal(g);
  }
  int added = 0;
  for (const memory::Segment& piece : scratch.Segments()) {
    // Kept even without progress (r̂ 0: it then adds no utility and is pruned in time), so the
    // graph shows every answer that came through.
    graph.AddNode(piece);
    ++added;
  }
  return added;
}

}  // namespace mira::llm
