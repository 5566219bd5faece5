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
  double high = 1.0;          // same cell, same direction, same action
  double mid = 0.7;           // same cell and action, another direction
  double low = 0.4;           // otherwise, directions one turn apart (d_a ± 1 mod 4 = d_m)
  bool use_direction = true;  // false for FrozenLake: cell and action only (a match is `high`)
};

// How agent steps are paired with a segment's steps.
//  kUnfold  the paper's tail alignment applied as the run unfolds: at every step the run so far
//           ends at the agent's current cell, and its tail is aligned with the segment where the
//           segment passes through that cell next, so the step is paired with the first step of
//           the segment at the same cell (in the segment's frame) after the last one the run was
//           paired with, and gets c·r̂·ρ·s. The alignment only moves forward along a segment: a
//           run that circles on stored cells is not paired with them again. A step on no stored
//           cell gets 0. Steps partway along a segment get credit before their phase ends, and
//           target-frame segments pair on every level.
//  kTail    the whole run's last n steps against the segment's last n (n the shorter length),
//           after the run has ended or been cut by the batch: credit only where the run ends
//           the way the segment ends.
enum class Alignment { kUnfold, kTail };
// "unfold", "tail".
const char* AlignmentName(Alignment a);

struct UtilityOptions {
  SimilarityLevels similarity;
  Alignment alignment = Alignment::kUnfold;
  // ρ's tokens: entity and action phase (the paper's), or also the colour a subgoal names.
  bool colour_tokens = false;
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
  bool completed = false;        // the run ends with its subgoal done
  bool last_in_episode = false;  // no run of its episode follows it in the trace
  bool episode_ended = false;    // its episode ends within the trace
  bool episode_success = false;  // ... terminated with a positive reward
  double episode_return = 0.0;   // the undiscounted return of its episode (when it ended)
  int Length() const { return end - begin; }
};

// Cuts the trace at episode and subgoal-phase boundaries.
std::vector<PhaseRun> PhaseRuns(const AgentTrace& trace);

// The highest plan stage each env's episode has reached so far, carried from batch to batch
// (an episode may span several), for the memory graph's stage clocks.
class EpisodeStages {
 public:
  struct Ended {
    uint64_t level = 0;
    int stage = 0;  // the highest stage the episode reached
  };
  explicit EpisodeStages(int num_envs = 0) : reached_(num_envs, -1) {}
  // Reads one batch's runs (PhaseRuns of `trace`, in trace order) and returns the episodes
  // that ended in it, in trace order.
  std::vector<Ended> Add(const AgentTrace& trace, std::span<const PhaseRun> runs);
  // Per env: the highest stage of its episode in progress (-1 before its first step).
  const std::vector<int>& Reached() const { return reached_; }
  void Restore(std::vector<int> reached) { reached_ = std::move(reached); }

 private:
  std::vector<int> reached_;
};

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

// Algorithm "Compute Utility Score" over every run, u = c_m · r̂_m · ρ(run tokens, ζ_m tokens) · s
// for the agent step and the segment step it is paired with (see Alignment). Candidate segments
// of a run: level-frame ones of its level and of any level, and target-frame ones anchored at
// its plan stage (the agent's cells then measured from its own subgoal's target). A step matched
// by several segments keeps the largest u; unmatched steps keep 0. `follows` gives, per run and
// segment met, the share of the aligned length whose cell and action agree.
UtilityResult ComputeUtility(const memory::Graph& graph, const AgentTrace& trace,
                             std::span<const PhaseRun> runs, const UtilityOptions& options);
// The same with tail alignment and colour tokens (the earlier behaviour).
UtilityResult ComputeUtility(const memory::Graph& graph, const AgentTrace& trace,
                             std::span<const PhaseRun> runs, const SimilarityLevels& levels);

}  // namespace mira::shaping
