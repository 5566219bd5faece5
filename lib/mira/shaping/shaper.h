// The advantage shaper MIRA hands PPO (rl::AdvantageShaper): on each collected batch it reads
// the rollout as an AgentTrace, splits it into subgoal phase runs, computes U from the memory
// graph (utility.h) and replaces the advantages by Ã = η·A + ξ·Ū·U (advantage.h). It keeps what
// it computed, which the graph's maintenance and the online trigger read after the update.
#pragma once

#include <vector>

#include "mira/memory/graph.h"
#include "mira/rl/ppo.h"
#include "mira/shaping/advantage.h"
#include "mira/shaping/schedule.h"
#include "mira/shaping/utility.h"

namespace mira::shaping {

// The rollout as the utility reads it.
AgentTrace TraceOf(const rl::Rollout& r);

struct ShaperOptions {
  UtilityOptions utility;
  double adv_floor = 0.05;            // the floor of Ū (shaping.adv_floor)
  bool before_normalisation = false;  // shape before advantage normalisation (shaping.order)
};

class UtilityShaper final : public rl::AdvantageShaper {
 public:
  // `graph` must outlive the shaper; it is read at every Shape.
  UtilityShaper(const memory::Graph& graph, const ShaperOptions& options);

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
  ShaperOptions options_;
  ShapingWeights weights_;
  std::vector<PhaseRun> runs_;
  UtilityResult result_;
  ShapingStats stats_;
};

}  // namespace mira::shaping
