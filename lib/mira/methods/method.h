// A training method as `mira train` drives it: one iteration at a time, with a state to
// checkpoint. MIRA and every baseline are Methods.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "mira/core/run_files.h"
#include "mira/env/episode.h"
#include "mira/experiment/experiment.h"
#include "mira/nn/actor_critic.h"
#include "mira/rl/ppo.h"

namespace mira::methods {

inline constexpr double kNotApplicable = std::numeric_limits<double>::quiet_NaN();

// One row of progress.csv (column names follow Stable-Baselines3's logger).
struct IterationStats {
  int64_t total_timesteps = 0;          // time/total_timesteps
  int64_t iterations = 0;               // time/iterations
  int64_t episodes = 0;                 // time/episodes
  double time_elapsed = 0.0;            // time/time_elapsed (s since training started)
  double fps = 0.0;                     // time/fps (frames per second of this iteration)
  double ep_rew_mean = kNotApplicable;  // rollout/*: over the last train.stats_window episodes
  double ep_len_mean = kNotApplicable;
  double success_rate = kNotApplicable;
  double approx_kl = kNotApplicable;  // train/*: only for methods that learn
  double clip_fraction = kNotApplicable;
  double entropy_loss = kNotApplicable;
  double explained_variance = kNotApplicable;
  double policy_gradient_loss = kNotApplicable;
  double value_loss = kNotApplicable;
  double loss = kNotApplicable;
  double learning_rate = kNotApplicable;
  double grad_norm = kNotApplicable;
  // The method's own columns (Method::ExtraColumns), in order.
  std::vector<double> extra;
  // Wall time of the iteration's two halves (for `mira bench train`; not in progress.csv).
  double rollout_seconds = 0.0;
  double update_seconds = 0.0;
  rl::PpoIterationStats::TimeSplit time;  // the PPO agent's split of those (zeros otherwise)
};

class Method {
 public:
  virtual ~Method() = default;
  // Collects one iteration's batch (train.batch_size steps) and learns from it where the method
  // learns; appends the episodes that ended and fills the train/* fields it has. Returns the
  // environment steps taken.
  virtual int64_t Iterate(std::vector<env::Episode>& finished, IterationStats& stats) = 0;
  // Everything needed to continue exactly, as a binary blob.
  virtual std::string SaveState() const = 0;
  // Restores SaveState(); throws core::RuntimeError when the blob does not fit this method.
  virtual void LoadState(std::string_view blob) = 0;
  // The policy network, for evaluation and the "best" checkpoint (nullptr when there is none).
  virtual const nn::ActorCritic* Policy() const { return nullptr; }
  // progress.csv columns of this method beyond the common ones (e.g. shaping/xi); Iterate
  // fills IterationStats::extra with one value per column, in this order.
  virtual std::vector<std::string> ExtraColumns() const { return {}; }
  // Called once before the first iteration of this process, with the run folder; `resumed`
  // when LoadState restored a checkpoint. Methods that ask an LLM before training (MIRA's
  // offline prior) do it here, logging to the run folder.
  virtual void Begin(const core::RunFolder& /*run*/, bool /*resumed*/) {}
  // Called after every iteration's row is written, with the run folder; `final` on the last
  // one. Methods with files of their own (MIRA's graph snapshots in memory/) write them here.
  virtual void AfterIteration(const IterationStats& /*stats*/, const core::RunFolder& /*run*/,
                              bool /*final*/) {}
};

// The method `experiment.method` names.
std::unique_ptr<Method> MakeMethod(const experiment::Experiment& experiment);

// The actor-critic the experiment's `model.*` keys and observation mode describe.
nn::ActorCriticSpec ModelSpec(const experiment::Experiment& experiment);

}  // namespace mira::methods
