// PPO as a method, and the pieces every PPO-based method builds on.
#include "mira/methods/ppo_method.h"

#include <cmath>

#include "mira/core/check.h"
#include "mira/core/error.h"
#include "mira/core/rng.h"
#include "mira/env/vec_env.h"
#include "mira/methods/method.h"
#include "mira/methods/registry.h"
#include "mira/rl/ppo.h"

namespace mira::methods {

env::VecEnv MakeVecEnv(const experiment::Experiment& x) {
  return env::VecEnv(x.env, x.obs, x.num_envs, x.train_levels, core::DeriveSeed(x.seed, "levels"));
}

void FillPpoStats(const rl::PpoIterationStats& s, IterationStats& stats) {
  stats.approx_kl = s.approx_kl;
  stats.clip_fraction = s.clip_fraction;
  stats.entropy_loss = s.entropy_loss;
  stats.explained_variance = s.explained_variance;
  stats.policy_gradient_loss = s.policy_gradient_loss;
  stats.value_loss = s.value_loss;
  stats.loss = s.loss;
  stats.learning_rate = s.learning_rate;
  stats.grad_norm = s.grad_norm;
  stats.rollout_seconds = s.rollout_seconds;
  stats.update_seconds = s.update_seconds;
  stats.time = s.time;
}

void CheckFinite(const rl::PpoIterationStats& s, const nn::ActorCritic& net) {
  if (!std::isfinite(s.loss)) throw core::RuntimeError("the PPO loss is not finite");
  const auto params = net.Params();
  for (const auto& t : net.ParamTensors()) {
    for (int k = 0; k < t.Size(); ++k) {
      if (!std::isfinite(params[t.offset + k])) {
        throw core::RuntimeError("parameter tensor '" + t.name + "' holds a non-finite value");
      }
    }
  }
}

rl::PpoOptions PpoOptionsFrom(const experiment::Experiment& x) {
  const experiment::PpoSection& p = x.ppo;
  rl::PpoOptions o;
  o.batch_mode = x.train.batch_mode;
  o.batch_size = x.train.batch_size;
  o.gamma = p.gamma;
  o.gae_lambda = p.gae_lambda;
  o.normalize_advantages = p.normalize_advantages;
  o.epochs = p.epochs;
  o.minibatch_size = p.minibatch_size;
  o.loss.clip = p.clip;
  o.loss.value_coef = p.value_coef;
  o.loss.value_clip = p.value_clip;
  o.loss.entropy_coef = p.entropy_coef;
  o.loss.kl_coef = p.kl_coef;
  o.kl_target = p.kl_target;
  o.kl_stop = p.kl_stop;
  o.max_grad_norm = p.max_grad_norm;
  o.grad_spike_clip = p.grad_spike_clip;
  o.grad_spike_window = p.grad_spike_window;
  o.adam.eps = p.adam_eps;
  o.threads = x.threads;
  if (p.lr_schedule == experiment::LrScheduleKind::kLinear) {
    // One update per minibatch: estimate the run's updates from its batches.
    const int64_t iterations =
        (x.train.total_frames + o.batch_size - 1) / std::max<int64_t>(o.batch_size, 1);
    const int64_t per_iteration =
        o.epochs * ((o.batch_size + o.minibatch_size - 1) / o.minibatch_size);
    o.lr = nn::LrSchedule::Linear(p.learning_rate, p.lr_final,
                                  std::max<int64_t>(1, iterations * per_iteration));
  } else {
    o.lr = nn::LrSchedule::Constant(p.learning_rate);
  }
  return o;
}

namespace {

// PPO on the experiment's VecEnv.
class PpoMethod final : public Method {
 public:
  explicit PpoMethod(const experiment::Experiment& x)
      : envs_(MakeVecEnv(x)), agent_(PpoOptionsFrom(x), ModelSpec(x), envs_, x.seed) {}

  int64_t Iterate(std::vector<env::Episode>& finished, IterationStats& stats) override {
    episodes_.clear();
    const rl::PpoIterationStats s = agent_.Iterate(episodes_);
    finished.insert(finished.end(), episodes_.begin(), episodes_.end());
    FillPpoStats(s, stats);
    CheckFinite(s, agent_.Network());
    return s.steps;
  }

  std::string SaveState() const override { return agent_.SaveState(); }
  void LoadState(std::string_view blob) override { agent_.LoadState(blob); }
  const nn::ActorCritic* Policy() const override { return &agent_.Network(); }

 private:
  env::VecEnv envs_;
  rl::PpoAgent agent_;
  std::vector<env::Episode> episodes_;
};

}  // namespace

nn::ActorCriticSpec ModelSpec(const experiment::Experiment& x) {
  nn::ActorCriticSpec spec;
  switch (x.obs) {
    case env::ObsMode::kSymbolic: spec.encoder = nn::ActorCriticSpec::Encoder::kSymbolicCnn; break;
    case env::ObsMode::kRgb: spec.encoder = nn::ActorCriticSpec::Encoder::kRgbCnn; break;
    case env::ObsMode::kIndex:
      spec.encoder = nn::ActorCriticSpec::Encoder::kOneHotMlp;
      spec.num_states = x.env.size * x.env.size;
      break;
  }
  const experiment::ModelSection& m = x.model;
  spec.conv_channels.assign(m.conv_channels.begin(), m.conv_channels.end());
  spec.rgb_tile_channels = m.rgb_tile_channels;
  spec.mlp_hidden.assign(m.mlp_hidden.begin(), m.mlp_hidden.end());
  spec.use_direction = m.use_direction && x.obs != env::ObsMode::kIndex;
  spec.head_hidden = m.head_hidden;
  spec.shared_trunk = m.shared_trunk;
  spec.init = m.init;
  const env::EnvDescription* desc = env::FindEnv(x.env.name);
  MIRA_CHECK(desc != nullptr, "unknown env");
  spec.num_actions = desc->num_actions;
  return spec;
}

std::unique_ptr<Method> MakePpo(const experiment::Experiment& x) {
  return std::make_unique<PpoMethod>(x);
}

}  // namespace mira::methods
