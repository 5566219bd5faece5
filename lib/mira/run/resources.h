// What a training run needs from the machine, checked before it starts: a run whose buffers
// cannot fit is refused with the numbers and the keys to lower, instead of dying in
// std::bad_alloc after its run folder was made.
#pragma once

#include <cstdint>
#include <string>

#include "mira/experiment/experiment.h"

namespace mira::run {

// The rollout buffers of one PPO iteration at their largest: PPO keeps every step of a batch
// twice (per env while collecting, in vectors that grow by doubling, then flat for the update).
struct RolloutMemory {
  uint64_t steps = 0;           // steps a batch may hold
  uint64_t bytes_per_step = 0;  // both copies: observation, log-probabilities, scalars, states
  uint64_t obs_bytes = 0;       // one observation
  uint64_t Bytes() const { return steps * bytes_per_step; }
};

// The rollout buffers `experiment` needs (steps 0 for methods without PPO: random, sole_llm).
// Complete-episode batches hold batch_size steps plus, for every env, the rest of the episode it
// is in when the batch fills: up to max_steps each, as in the first iterations, whose episodes
// mostly run to the step limit. Fragments hold batch_size / num_envs steps per env (at least 1).
// Networks, envs and the update's scratch come on top.
RolloutMemory EstimateRolloutMemory(const experiment::Experiment& experiment);

// Throws core::ConfigError with the estimate, `available_bytes` (as `source` names it) and the
// keys that lower it, when the rollout buffers alone need more than is available.
void CheckRolloutMemory(const experiment::Experiment& experiment, uint64_t available_bytes,
                        const std::string& source);

// CheckRolloutMemory against what this machine has available now (core::AvailableMemoryBytes);
// nothing when that cannot be read.
void CheckTrainingMemory(const experiment::Experiment& experiment);

}  // namespace mira::run
