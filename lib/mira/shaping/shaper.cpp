#include "mira/shaping/shaper.h"

#include <span>

#include "mira/core/check.h"

namespace mira::shaping {

void PhaseRecorder::Begin(int num_envs) {
  per_env_.resize(num_envs);
  for (Steps& s : per_env_) {
    s.states.clear(), s.subgoals.clear(), s.distances.clear(), s.levels.clear();
  }
}

void PhaseRecorder::Record(int env, const env::Env& e, uint64_t level, int episode_step) {
  Steps& s = per_env_[env];
  const env::Subgoal subgoal = env::CurrentSubgoal(e);
  // The distance (a shortest-path search) only where a phase run starts: the first step of the
  // batch, of an episode, or of another subgoal phase; a run's later steps are not read.
  const bool continues =
      !s.subgoals.empty() && episode_step > 0 && s.subgoals.back().stage == subgoal.stage;
  s.states.push_back(e.Symbolic());
  s.subgoals.push_back(subgoal);
  s.distances.push_back(continues ? kDistanceNotComputed
                                  : env::PhaseCompletionDistance(e, subgoal));
  s.levels.push_back(level);
}

void PhaseRecorder::Flatten() {
  states_.clear(), subgoals_.clear(), distances_.clear(), levels_.clear();
  for (const Steps& s : per_env_) {
    states_.insert(states_.end(), s.states.begin(), s.states.end());
    subgoals_.insert(subgoals_.end(), s.subgoals.begin(), s.subgoals.end());
    distances_.insert(distances_.end(), s.distances.begin(), s.distances.end());
    levels_.insert(levels_.end(), s.levels.begin(), s.levels.end());
  }
}

AgentTrace TraceOf(const rl::Rollout& r, const PhaseRecorder& recorded) {
  MIRA_CHECK(recorded.States().size() == static_cast<size_t>(r.size),
             "the phase recorder did not record this rollout");
  AgentTrace t;
  t.states = recorded.States();
  t.actions = r.actions;
  t.subgoals = recorded.Subgoals();
  t.distances = recorded.Distances();
  t.levels = recorded.Levels();
  t.env_index = r.env_index;
  t.episode_step = r.episode_step;
  t.ends = r.ends;
  t.rewards = r.rewards;
  return t;
}

UtilityShaper::UtilityShaper(const memory::Graph& graph, const PhaseRecorder& recorded,
                             const ShaperOptions& options)
    : graph_(graph), recorded_(recorded), options_(options) {}

void UtilityShaper::Shape(rl::Rollout& r) {
  const AgentTrace trace = TraceOf(r, recorded_);
  runs_ = PhaseRuns(trace);
  result_ = ComputeUtility(graph_, trace, runs_, options_.utility);
  stats_ = ShapeAdvantages(std::span<float>(r.advantages).first(r.size),
                           std::span<const float>(result_.u).first(r.size), weights_,
                           options_.adv_floor);
}

}  // namespace mira::shaping
