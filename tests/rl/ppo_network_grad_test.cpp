// The whole PPO loss, through the actor-critic, against central finite differences of the
// parameters in double precision: what the optimiser actually follows.
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "mira/core/rng.h"
#include "mira/nn/actor_critic.h"
#include "mira/nn/distributions.h"
#include "mira/rl/ppo_loss.h"
#include "nn/grad_check.h"

using mira::nn::ActorCriticSpec;
using mira::nn::ActorCriticT;
using mira::rl::PpoBatchView;
using mira::rl::PpoLoss;
using mira::rl::PpoLossConfig;

TEST_CASE("PPO loss gradient through the network matches finite differences", "[rl][ppo]") {
  ActorCriticSpec spec;
  spec.encoder = ActorCriticSpec::Encoder::kSymbolicCnn;
  spec.conv_channels = {3, 4, 5};
  spec.head_hidden = 6;
  spec.num_actions = 7;
  spec.use_direction = true;
  ActorCriticT<double> net(spec, 11);
  const int n = 6, a = spec.num_actions;
  mira::core::Rng rng(3);
  std::vector<uint8_t> obs(static_cast<size_t>(n) * net.ObsBytes());
  for (auto& b : obs) b = static_cast<uint8_t>(rng.UniformInt(0, 11));
  std::vector<int> dirs(n), actions(n);
  for (int i = 0; i < n; ++i) {
    dirs[i] = static_cast<int>(rng.UniformInt(0, 4));
    actions[i] = static_cast<int>(rng.UniformInt(0, a));
  }
  std::vector<double> advantages(n), returns(n), old_values(n);
  for (int i = 0; i < n; ++i) {
    advantages[i] = 2 * rng.UniformDouble() - 1;
    returns[i] = rng.UniformDouble();
    old_values[i] = rng.UniformDouble() * 0.1;
  }
  auto ws = net.MakeWorkspace(n);
  std::vector<double> logits(static_cast<size_t>(n) * a), values(n);
  // The behaviour policy: the network's own distribution, moved a little.
  net.Forward(obs, dirs, n, *ws, logits, values);
  std::vector<double> old_log_probs(logits.size());
  for (auto& z : logits) z += 0.3 * (rng.UniformDouble() - 0.5);
  mira::nn::LogSoftmax<double>(logits, a, old_log_probs);

  PpoLossConfig config;
  config.clip = 0.2, config.value_coef = 0.5, config.value_clip = 0.0;
  config.entropy_coef = 0.05, config.kl_coef = 0.2;
  std::vector<double> dlogits(logits.size()), dvalues(n);
  const auto loss_of = [&](std::span<double> ls, std::span<double> vs, bool gradient) {
    PpoBatchView<double> view{n,          a,          ls,     vs, actions, old_log_probs,
                              old_values, advantages, returns};
    std::vector<double> gz(ls.size()), gv(vs.size());
    const double loss = PpoLoss<double>(view, config, gz, gv).loss;
    if (gradient) dlogits = gz, dvalues = gv;
    return loss;
  };
  net.Forward(obs, dirs, n, *ws, logits, values);
  loss_of(logits, values, true);
  std::vector<double> grads(net.NumParams(), 0.0);
  net.Backward(*ws, dlogits, dvalues, grads);

  // The slow reference: central differences of the whole loss in every parameter.
  auto probe_ws = net.MakeWorkspace(n);
  std::vector<double> pl(logits.size()), pv(n);
  const auto numeric = mira::nn::testing::NumericGradient(net.Params(), [&] {
    net.Forward(obs, dirs, n, *probe_ws, pl, pv);
    return loss_of(pl, pv, false);
  });
  const double worst = mira::nn::testing::MaxRelativeError(grads, numeric);
  CHECK(worst < 1e-5);
}
