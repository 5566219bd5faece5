// What MIRA hands PPO each iteration: the recorder of each step's symbolic state, subgoal, phase
// distance and level (rl::StepRecorder), and the advantage shaper (rl::AdvantageShaper), which
// reads the rollout and the recorder as an AgentTrace, splits it into subgoal phase runs,
// computes U from the memory graph (utility.h) and replaces the advantages by Ã = η·A + ξ·Ū·U
// (advantage.h). It keeps what it computed, which the graph's maintenance and the online trigger
// read after the update.
#pragma once

#include <cstdint>
#include <vector>

#include "mira/env/subgoal.h"
#include "mira/memory/graph.h"
#include "mira/rl/ppo.h"
#include "mira/shaping/advantage.h"
#include "mira/shaping/schedule.h"
#include "mira/shaping/utility.h"

namespace mira::shaping {

// AgentTrace::distances of a step that continues its phase run (only run starts are searched).
inline constexpr int kDistanceNotComputed = -2;

// Per step, before its action: the symbolic state, the subgoal the env's plan assigns, the
// actions still needed to complete that subgoal (env::PhaseCompletionDistance; kUnreachable =
// -1) at the first step of each run of one phase (kDistanceNotComputed on the run's later
// steps: the search costs), the level seed. After each collection, flat in the Rollout's order.
class PhaseRecorder final : public rl::StepRecorder {
 public:
  void Begin(int num_envs) override;
  void Record(int env, const env::Env& e, uint64_t level, int episode_step) override;
  void Flatten() override;

  const std::vector<env::SymbolicState>& States() const { return states_; }
  const std::vector<env::Subgoal>& Subgoals() const { return subgoals_; }
  const std::vector<int>& Distances() const { return distances_; }
  const std::vector<uint64_t>& Levels() const { return levels_; }

 private:
  struct Steps {
    std::vector<env::SymbolicState> states;
    std::vector<env::Subgoal> subgoals;
    std::vector<int> distances;
    std::vector<uint64_t> levels;
  };
  std::vector<Steps> per_env_;
  std::vector<env::SymbolicState> states_;
  std::vector<env::Subgoal> subgoals_;
  std::vector<int> distances_;
  std::vector<uint64_t> levels_;
};

// The rollout and what `recorded` holds of its steps, as the utility reads it.
AgentTrace TraceOf(const rl::Rollout& r, const PhaseRecorder& recorded);

struct ShaperOptions {
  UtilityOptions utility;
  double adv_floor = 0.05;            // the floor of Ū (shaping.adv_floor)
  bool before_normalisation = false;  // shape before advantage normalisation (shaping.order)
};

class UtilityShaper final : public rl::AdvantageShaper {
 public:
  // `graph` and `recorded` (the recorder of the same iterations) must outlive the shaper; they
  // are read at every Shape.
  UtilityShaper(const memory::Graph& graph, const PhaseRecorder& recorded,
                const ShaperOptions& options);

  // ξ and η for the next batch.
  void SetWeights(const ShapingWeights& w) { weights_ = w; }
  bool BeforeNormalisation() const override { return options_.before_normalisation; }
  void Shape(rl::Rollout& r) override;

  // Of the last batch shaped: its phase runs, U with the segments that contributed, the stats.
  const std::vector<PhaseRun>& Runs() const { return runs_; }
  const UtilityResult& Result() const { return result_; }
  const ShapingStats& Stats() const { return stats_; }

 private:
  const memory::Graph& graph_;
  const PhaseRecorder& recorded_;
  ShaperOptions options_;
  ShapingWeights weights_;
  std::vector<PhaseRun> runs_;
  UtilityResult result_;
  ShapingStats stats_;
};

}  // namespace mira::shaping
