// PpoAgent on two threads: the rollout forward and every minibatch are split between them (each
// part's loss and gradient a share of the minibatch's mean), and the parameters' ranges between
// them for the gradient sum and Adam. The result repeats bit for bit and follows one thread's to
// float rounding.
#include <catch2/catch.hpp>
#include <vector>

#include "mira/env/vec_env.h"
#include "mira/nn/actor_critic.h"
#include "mira/rl/ppo.h"

namespace mira::rl {
namespace {

struct Outcome {
  std::vector<PpoIterationStats> stats;
  std::vector<float> params;
};

Outcome Train(int threads, double max_grad_norm) {
  env::EnvParams params;
  params.name = "doorkey";
  params.size = 5;
  params.max_steps = 40;
  // 16 envs and minibatches of 64: both split on two threads.
  env::VecEnv envs(params, env::ObsMode::kSymbolic, 16, {0, 1, 2, 3, 4, 5, 6, 7}, 1);
  PpoOptions options;
  options.batch_mode = BatchMode::kFragments;
  options.batch_size = 256;
  options.epochs = 2;
  options.minibatch_size = 64;
  options.max_grad_norm = max_grad_norm;
  options.threads = threads;
  nn::ActorCriticSpec spec;
  spec.num_actions = envs.NumActions();
  PpoAgent agent(options, spec, envs, 3);
  Outcome out;
  std::vector<env::Episode> finished;
  for (int i = 0; i < 3; ++i) out.stats.push_back(agent.Iterate(finished, nullptr, nullptr));
  const auto p = agent.Network().Params();
  out.params.assign(p.begin(), p.end());
  return out;
}

}  // namespace

TEST_CASE("PPO on two threads repeats bit for bit and follows one thread to rounding",
          "[rl][ppo][threads]") {
  for (const double clip : {0.0, 0.05}) {
    CAPTURE(clip);
    const Outcome one = Train(1, clip);
    const Outcome two = Train(2, clip);
    const Outcome again = Train(2, clip);
    CHECK(two.params == again.params);
    REQUIRE(two.stats.size() == one.stats.size());
    for (size_t i = 0; i < one.stats.size(); ++i) {
      CHECK(two.stats[i].approx_kl == again.stats[i].approx_kl);
      CHECK(two.stats[i].minibatch_updates == 8);
    }
    // The first iteration's first minibatch meets the same network on the same rollout; what
    // follows drifts only by the order of float sums.
    const PpoIterationStats& a = one.stats[0];
    const PpoIterationStats& b = two.stats[0];
    CHECK(b.value_loss == Approx(a.value_loss).epsilon(1e-3));
    CHECK(b.entropy_loss == Approx(a.entropy_loss).epsilon(1e-3));
    CHECK(b.policy_gradient_loss == Approx(a.policy_gradient_loss).margin(1e-4));
    CHECK(b.grad_norm == Approx(a.grad_norm).epsilon(1e-3));
    CHECK(b.approx_kl == Approx(a.approx_kl).margin(1e-4));
    if (clip > 0) CHECK(a.grad_norm > clip);  // the clip acted
  }
}

}  // namespace mira::rl
