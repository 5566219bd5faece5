// What every PPO-based method (PPO, MIRA, HRL, LLM-RS, LLM4Teach) builds on: the VecEnv and PPO
// settings an experiment describes, episode records, the train/* columns of a PPO iteration.
#pragma once

#include <memory>

#include "mira/env/vec_env.h"
#include "mira/experiment/experiment.h"
#include "mira/methods/method.h"
#include "mira/rl/ppo.h"

namespace mira::methods {

// The experiment's training VecEnv (env.num_envs envs on env.train_levels).
env::VecEnv MakeVecEnv(const experiment::Experiment& x);
// The ppo.* keys as PpoOptions.
rl::PpoOptions PpoOptionsFrom(const experiment::Experiment& x);
// The train/* columns and timings of a PPO iteration.
void FillPpoStats(const rl::PpoIterationStats& s, IterationStats& stats);
// A NaN or Inf stops the run with the tensor that holds it (core::RuntimeError); the last
// checkpoint is untouched.
void CheckFinite(const rl::PpoIterationStats& s, const nn::ActorCritic& net);

}  // namespace mira::methods
