// Pieces the methods share (methods.cpp, mira.cpp): the VecEnv and PPO settings an experiment
// describes, episode records, the train/* columns of a PPO iteration.
#pragma once

#include <memory>

#include "mira/env/vec_env.h"
#include "mira/methods/experiment.h"
#include "mira/methods/method.h"
#include "mira/methods/train.h"
#include "mira/rl/ppo.h"

namespace mira::methods {

// The experiment's training VecEnv (env.num_envs envs on env.train_levels).
env::VecEnv MakeVecEnv(const Experiment& x);
// The ppo.* keys as PpoOptions.
rl::PpoOptions PpoOptionsFrom(const Experiment& x);
// Success is MiniGrid's: the episode terminated with a positive reward.
EpisodeRecord Record(const rl::FinishedEpisode& e);
// The train/* columns and timings of a PPO iteration.
void FillPpoStats(const rl::PpoIterationStats& s, IterationStats& stats);
// A NaN or Inf stops the run with the tensor that holds it (core::RuntimeError); the last
// checkpoint is untouched.
void CheckFinite(const rl::PpoIterationStats& s, const nn::ActorCritic& net);

// MIRA (mira.cpp) and the LLM baselines (hrl.cpp, sole_llm.cpp, llm_rs.cpp, llm4teach.cpp).
std::unique_ptr<Method> MakeMira(const Experiment& x);
std::unique_ptr<Method> MakeSoleLlm(const Experiment& x);
std::unique_ptr<Method> MakeHrl(const Experiment& x);
std::unique_ptr<Method> MakeLlmRs(const Experiment& x);
std::unique_ptr<Method> MakeLlm4Teach(const Experiment& x);

}  // namespace mira::methods
