// Prior graphs from the env's own shortest plans: what a perfectly accurate teacher would give.
// They stand in for an offline LLM answer in experiments and tests (`mira graph oracle`), and
// bound from above what any LLM prior can do. Not a language model.
#pragma once

#include <cstdint>
#include <vector>

#include "mira/env/env.h"
#include "mira/memory/graph.h"

namespace mira::memory {

struct OracleOptions {
  int from_stage = 0;       // plan stages before this one get no segment (DoorKey 2: after the key)
  double confidence = 1.0;  // c of every segment
  int max_steps = 1000;     // actions per level at most
};

// For each level: the env's plan played from the level's start (env/planner.h), one segment per
// subgoal phase from `from_stage` on, serving that phase's subgoal (the last phase of a
// successful plan serves the final goal). Goals: the final goal with the plan's subgoals in
// order. Segments are offline-prior nodes (source offline_llm) with r̂ estimated from the level.
Graph OraclePrior(const env::EnvParams& params, const std::vector<uint64_t>& levels,
                  const OracleOptions& options);

// The largest oracle prior a run may start from. Utility lookups and graph snapshots grow with
// the segments: on DoorKey-5x5, 4.8M segments (a prior over a million levels) trained at 113
// frames/s instead of 7,000 and wrote 1.2 GB snapshots every 10 iterations. 50,000 is over a
// hundred times the prior of a 64-level experiment (about 320) and keeps a snapshot near 12 MB.
inline constexpr double kMaxOracleSegments = 50'000;

// The segments OraclePrior would hold for `levels`, from the plans of the first `sample` of
// them scaled to all (a generator's levels have plans of like length): known in milliseconds,
// where building a prior over a million levels takes minutes.
double EstimateOracleSegments(const env::EnvParams& params, const std::vector<uint64_t>& levels,
                              const OracleOptions& options, size_t sample = 16);

}  // namespace mira::memory
