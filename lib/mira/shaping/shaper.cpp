#include "mira/shaping/shaper.h"

#include <span>

namespace mira::shaping {

AgentTrace TraceOf(const rl::Rollout& r) {
  AgentTrace t;
  t.states = r.states;
  t.actions = r.actions;
  t.subgoals = r.subgoals;
  t.distances = r.distances;
  t.levels = r.levels;
  t.env_index = r.env_index;
  t.episode_step = r.episode_step;
  t.ends = r.ends;
  t.rewards = r.rewards;
  return t;
}

UtilityShaper::UtilityShaper(const memory::Graph& graph, const ShaperOptions& options)
    : graph_(graph), options_(options) {}

void UtilityShaper::Shape(rl::Rollout& r) {
  const AgentTrace trace = TraceOf(r);
  runs_ = PhaseRuns(trace);
  result_ = ComputeUtility(graph_, trace, runs_, options_.utility);
  stats_ = ShapeAdvantages(std::span<float>(r.advantages).first(r.size),
                           std::span<const float>(result_.u).first(r.size), weights_,
                           options_.adv_floor);
}

}  // namespace mira::shaping
