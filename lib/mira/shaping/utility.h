// The utility signal (paper section 3.3, appendix "Utility Computation"):
//   U_t = c_m · r̂_m · ρ(ζ_a, ζ_m) · s((o_t, a_t), (o_t', a_t')_τm)
// with the Similarity Score s, the Goal Alignment ρ and the Compute-Utility tail alignment.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "mira/env/env.h"
#include "mira/env/subgoal.h"
#include "mira/memory/graph.h"

namespace mira::shaping {

// The levels of the Similarity Score algorithm.
struct SimilarityLevels {
  double high = 1.0;  // same cell, same direction, same action
  double mid = 0.7;   // same cell and action, another direction
  double low = 0.4;   // directions within one turn of each other (equal or ±1 mod 4)
  bool use_direction = true;  // false for FrozenLake: cell and action only (a match is `high`)
};

// Algorithm "Similarity Score s" for an agent transition and a stored one.
double Similarity(const memory::Step& agent, const memory::Step& node, const SimilarityLevels& l);

// Algorithm "Goal Alignment ρ": Jaccard similarity of the two token sets.
inline double GoalAlignment(memory::TokenSet agent, memory::TokenSet node) {
  return memory::Jaccard(agent, node);
}

// The agent's batch as the utility reads it (spans over rl::Rollout, sample-major; steps of one
// env are consecutive and in time order).
struct AgentTrace {
  std::span<const env::SymbolicState> states;
  std::span<const int> actions;
  std::span<const env::Subgoal> subgoals;
  std::span<const int> distances;  // PhaseCompletionDistance at each phase run's first step
  std::span<const uint64_t> levels;
  std::span<const int> env_index;
  std::span<const int> episode_step;
  std::span<const uint8_t> ends;  // rl::StepEnd
  std::span<const float> rewards;
  int Size() const { return static_cast<int>(actions.size()); }
};

// A maximal run of consecutive steps of one episode that share a subgoal phase (plan stage).
struct PhaseRun {
  int begin = 0;  // [begin, end) in the trace
  int end = 0;
  env::Subgoal subgoal;
  memory::TokenSet tokens = 0;
  uint64_t level = 0;
  bool completed = false;      // the run ends with its subgoal done
  bool last_in_episode = false;  // no run of its episode follows it in the trace
  bool episode_ended = false;  // its episode ends within the trace
  bool episode_success = false;  // ... terminated with a positive reward
  double episode_return = 0.0;   // the undiscounted return of its episode (when it ended)
  int Length() const { return end - begin; }
};

// Cuts the trace at episode and subgoal-phase boundaries.
std::vector<PhaseRun> PhaseRuns(const AgentTrace& trace);

// How closely a run followed one segment.
struct Follow {
  uint64_t segment = 0;
  double fraction = 0.0;  // aligned steps with the same cell and action / the aligned length
};

struct UtilityResult {
  std::vector<float> u;                      // per trace step, in [0, 1] (before any scaling)
  std::vector<uint64_t> contributors;        // segments with some u > 0, ids ascending, unique
  std::vector<std::vector<Follow>> follows;  // per run: the candidate segments it met
};

// Algorithm "Compute Utility Score" over every run: each run's tail is aligned with each
// candidate segment (those of its level, then those of any level): the run's last
// n = min(run length, segment length) steps against the segment's last n, and
// u = c_m · r̂_m · ρ(run tokens, ζ_m tokens) · s. A step matched by several segments keeps the
// largest u; unmatched steps keep 0.
UtilityResult ComputeUtility(const memory::Graph& graph, const AgentTrace& trace,
                             std::span<const PhaseRun> runs, const SimilarityLevels& levels);

}  // namespace mira::shaping
