// Evaluation: a policy plays given levels, with sampled or greedy actions, and nothing learns.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "mira/env/env.h"
#include "mira/env/episode.h"
#include "mira/nn/actor_critic.h"

namespace mira::rl {

// What carrying out one chosen action took (an option may take several env steps).
struct Executed {
  double reward = 0.0;  // the env's rewards, summed
  int steps = 0;
  bool terminated = false;
  bool truncated = false;
};

struct EvalOptions {
  int episodes = 100;   // episode k plays levels[k % levels.size()]
  bool greedy = false;  // most likely action instead of a sample
  int parallel = 16;    // envs stepped as one forward batch
  uint64_t seed = 0;    // the action-sampling stream
  // Carries out the network's action `action` in env slot `slot` (default: one Step). Called
  // with `episode_start` on the first decision of each episode.
  std::function<Executed(int slot, env::Env& env, int action, bool episode_start)> execute;
};

// Plays `options.episodes` episodes of `params` on `levels` with `net`, in level order.
std::vector<env::Episode> Evaluate(const nn::ActorCritic& net, const env::EnvParams& params,
                                   env::ObsMode mode, const std::vector<uint64_t>& levels,
                                   const EvalOptions& options);

}  // namespace mira::rl
