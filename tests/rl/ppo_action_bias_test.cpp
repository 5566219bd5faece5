// PpoAgent with an ActionBias: the bias steers the behaviour policy that collects the batch, and
// the rollout's stored behaviour log-probabilities are those of the biased logits (checked
// against the pre-update network's own forward on the stored observations).
#include <catch2/catch.hpp>
#include <cmath>
#include <span>
#include <vector>

#include "mira/env/vec_env.h"
#include "mira/nn/actor_critic.h"
#include "mira/nn/distributions.h"
#include "mira/rl/ppo.h"

namespace mira::rl {
namespace {

constexpr int kDiscouraged = 2;    // MiniGrid's "forward"
constexpr float kPenalty = 50.0f;  // e^-50: never sampled in a few hundred steps
constexpr int kNumEnvs = 4;

// Takes kPenalty off one action's logit in every env, counting its calls.
class DiscourageOne final : public ActionBias {
 public:
  void Bias(int env, std::span<float> logits) override {
    REQUIRE(env >= 0);
    REQUIRE(env < kNumEnvs);
    logits[kDiscouraged] -= kPenalty;
    ++calls;
  }
  int calls = 0;
};

}  // namespace

TEST_CASE("an action bias steers collection and the stored behaviour log-probs include it",
          "[rl][ppo][injection]") {
  env::EnvParams params;
  params.name = "doorkey";
  params.size = 5;
  env::VecEnv envs(params, env::ObsMode::kSymbolic, kNumEnvs, {0, 1, 2, 3}, 1);
  PpoOptions options;
  options.batch_mode = BatchMode::kFragments;
  options.batch_size = 256;
  options.epochs = 1;
  options.minibatch_size = 64;
  options.threads = 2;
  nn::ActorCriticSpec spec;
  spec.num_actions = envs.NumActions();
  PpoAgent agent(options, spec, envs, 7);
  // The behaviour network: Iterate updates the agent's after collecting.
  const nn::ActorCritic behaviour = agent.Network();

  DiscourageOne bias;
  std::vector<env::Episode> finished;
  agent.Iterate(finished, nullptr, &bias);
  const Rollout& r = agent.LastRollout();
  const int a = r.num_actions;
  REQUIRE(r.size == 256);
  REQUIRE(a == spec.num_actions);
  CHECK(bias.calls == r.size);
  REQUIRE(r.log_probs.size() == static_cast<size_t>(r.size) * a);

  // (a) The discouraged action is never taken; the others still are.
  std::vector<int> counts(a, 0);
  for (int action : r.actions) ++counts[action];
  CHECK(counts[kDiscouraged] == 0);
  int used = 0;
  for (int c : counts) used += c > 0 ? 1 : 0;
  CHECK(used == a - 1);

  // (b) Stored log-probs = log-softmax(behaviour logits - bias), row by row.
  auto ws = behaviour.MakeWorkspace(r.size);
  std::vector<float> logits(static_cast<size_t>(r.size) * a), values(r.size);
  behaviour.Forward(r.obs, r.directions, r.size, *ws, logits, values);
  std::vector<float> expected(logits.size()), unbiased(logits.size());
  nn::LogSoftmax<float>(logits, a, unbiased);
  for (int t = 0; t < r.size; ++t) logits[static_cast<size_t>(t) * a + kDiscouraged] -= kPenalty;
  nn::LogSoftmax<float>(logits, a, expected);
  for (size_t i = 0; i < expected.size(); ++i) {
    INFO("step " << i / a << " action " << i % a);
    REQUIRE(r.log_probs[i] == Approx(expected[i]).margin(1e-4));
  }
  // Not the unbiased policy: the discouraged action's log-prob carries the whole penalty.
  for (int t = 0; t < r.size; ++t) {
    const size_t at = static_cast<size_t>(t) * a + kDiscouraged;
    CHECK(r.log_probs[at] < unbiased[at] - 0.9f * kPenalty);
  }
}

}  // namespace mira::rl
