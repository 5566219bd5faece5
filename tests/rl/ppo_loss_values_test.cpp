// The PPO loss's values pinned by hand on two-action samples: the clipped surrogate on both sides
// of the clip with both signs of the advantage, the PPO2 value clip (the larger of the two
// errors, no gradient once the clipped branch is taken outside the range), the entropy and KL
// terms and their gradients. The gradient test (ppo_loss_test.cpp) compares the gradient with
// the loss itself, so a loss computed the wrong way but consistently would pass there; here every
// expected number is worked out in the comments, never taken from the program.
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "mira/rl/ppo_loss.h"

using mira::rl::PpoBatchView;
using mira::rl::PpoLoss;
using mira::rl::PpoLossConfig;
using mira::rl::PpoLossStats;

namespace {

// Policies over two actions, as logits and as log-probabilities.
//   [1/2, 1/2]: logits (0, 0).
//   [1/4, 3/4]: logits (0, ln 3), since softmax gives 1 / (1 + 3) and 3 / (1 + 3).
const std::vector<double> kHalfLogits = {0.0, 0.0};
const std::vector<double> kQuarterLogits = {0.0, std::log(3.0)};
const std::vector<double> kHalfLogProbs = {std::log(0.5), std::log(0.5)};
const std::vector<double> kThirdLogProbs = {std::log(1.0 / 3.0), std::log(2.0 / 3.0)};

// One sample of two actions, action 0 taken.
struct Sample {
  std::vector<double> logits = kHalfLogits;
  std::vector<double> old_log_probs = kHalfLogProbs;
  double advantage = 0.0;
  double value = 0.0;
  double old_value = 0.0;
  double ret = 0.0;
};

struct Result {
  PpoLossStats stats;
  std::vector<double> dlogits, dvalues;
};

Result Loss(const std::vector<Sample>& samples, const PpoLossConfig& config) {
  std::vector<double> logits, old_log_probs, values, old_values, advantages, returns;
  std::vector<int> actions;
  for (const Sample& s : samples) {
    logits.insert(logits.end(), s.logits.begin(), s.logits.end());
    old_log_probs.insert(old_log_probs.end(), s.old_log_probs.begin(), s.old_log_probs.end());
    values.push_back(s.value);
    old_values.push_back(s.old_value);
    advantages.push_back(s.advantage);
    returns.push_back(s.ret);
    actions.push_back(0);
  }
  const int n = static_cast<int>(samples.size());
  const PpoBatchView<double> view{n,          2,          logits, values, actions, old_log_probs,
                                  old_values, advantages, returns};
  Result r;
  r.dlogits.assign(logits.size(), 99.0);  // overwritten
  r.dvalues.assign(values.size(), 99.0);
  r.stats = PpoLoss(view, config, std::span<double>(r.dlogits), std::span<double>(r.dvalues));
  return r;
}

PpoLossConfig SurrogateOnly() {
  PpoLossConfig c;
  c.clip = 0.2, c.value_coef = 0, c.value_clip = 0, c.entropy_coef = 0, c.kl_coef = 0;
  return c;
}

// Ratio p(a0) / q(a0): 1.5 with the current [1/2, 1/2] against the behaviour's [1/3, 2/3],
// 0.5 with [1/4, 3/4] against [1/2, 1/2]. Both leave [0.8, 1.2] (clip 0.2).
Sample RatioOneAndHalf(double advantage) {
  Sample s;
  s.logits = kHalfLogits;
  s.old_log_probs = kThirdLogProbs;
  s.advantage = advantage;
  return s;
}

Sample RatioHalf(double advantage) {
  Sample s;
  s.logits = kQuarterLogits;
  s.old_log_probs = kHalfLogProbs;
  s.advantage = advantage;
  return s;
}

}  // namespace

TEST_CASE("PPO surrogate by hand: a ratio above 1 + eps", "[rl][ppo][ppo_values]") {
  SECTION("positive advantage: the clipped branch, no gradient") {
    // min(1.5 * 2, 1.2 * 2) = 2.4, loss -2.4; the ratio is held at 1.2, so d/dz = 0.
    const Result r = Loss({RatioOneAndHalf(2.0)}, SurrogateOnly());
    CHECK(r.stats.policy_loss == Approx(-2.4));
    CHECK(r.stats.loss == Approx(-2.4));
    CHECK(r.stats.clip_fraction == 1.0);
    CHECK(r.dlogits[0] == 0.0);
    CHECK(r.dlogits[1] == 0.0);
  }
  SECTION("negative advantage: the unclipped branch carries the gradient") {
    // min(1.5 * -2, 1.2 * -2) = -3, loss 3. d(-r A)/d log p0 = -A r = 3, and
    // d log p0 / dz = (1 - p0, -p1) = (0.5, -0.5): the gradient is (1.5, -1.5).
    const Result r = Loss({RatioOneAndHalf(-2.0)}, SurrogateOnly());
    CHECK(r.stats.policy_loss == Approx(3.0));
    CHECK(r.stats.clip_fraction == 1.0);
    CHECK(r.dlogits[0] == Approx(1.5));
    CHECK(r.dlogits[1] == Approx(-1.5));
  }
}

TEST_CASE("PPO surrogate by hand: a ratio below 1 - eps", "[rl][ppo][ppo_values]") {
  SECTION("positive advantage: the unclipped branch carries the gradient") {
    // min(0.5 * 2, 0.8 * 2) = 1, loss -1. -A r = -1, d log p0 / dz = (1 - 1/4, -3/4): the
    // gradient is (-0.75, 0.75).
    const Result r = Loss({RatioHalf(2.0)}, SurrogateOnly());
    CHECK(r.stats.policy_loss == Approx(-1.0));
    CHECK(r.stats.clip_fraction == 1.0);
    CHECK(r.dlogits[0] == Approx(-0.75));
    CHECK(r.dlogits[1] == Approx(0.75));
  }
  SECTION("negative advantage: the lower clip holds the ratio at 0.8") {
    // min(0.5 * -2, 0.8 * -2) = -1.6, loss 1.6, no gradient. Without the lower clip the
    // surrogate would be -1 (loss 1) with a gradient.
    const Result r = Loss({RatioHalf(-2.0)}, SurrogateOnly());
    CHECK(r.stats.policy_loss == Approx(1.6));
    CHECK(r.stats.clip_fraction == 1.0);
    CHECK(r.dlogits[0] == 0.0);
    CHECK(r.dlogits[1] == 0.0);
  }
}

TEST_CASE("PPO surrogate by hand: a ratio inside the clip range", "[rl][ppo][ppo_values]") {
  // Ratio 1 (the same policy): surrogate r A = 2 on both branches, loss -2, no clipping, and the
  // gradient flows: -A r = -2 times (1/2, -1/2) = (-1, 1).
  Sample s;
  s.advantage = 2.0;
  const Result r = Loss({s}, SurrogateOnly());
  CHECK(r.stats.policy_loss == Approx(-2.0));
  CHECK(r.stats.clip_fraction == 0.0);
  CHECK(r.dlogits[0] == Approx(-1.0));
  CHECK(r.dlogits[1] == Approx(1.0));
}

TEST_CASE("PPO surrogate by hand: a batch averages its samples", "[rl][ppo][ppo_values]") {
  // The five samples above: surrogates 2.4, -3, 1, -1.6 and 2 sum to 0.8, so the loss is
  // -0.8 / 5 = -0.16; four of five ratios left the range; each gradient is divided by 5.
  Sample inside;
  inside.advantage = 2.0;
  const Result r =
      Loss({RatioOneAndHalf(2.0), RatioOneAndHalf(-2.0), RatioHalf(2.0), RatioHalf(-2.0), inside},
           SurrogateOnly());
  CHECK(r.stats.policy_loss == Approx(-0.16));
  CHECK(r.stats.loss == Approx(-0.16));
  CHECK(r.stats.clip_fraction == Approx(0.8));
  const std::vector<double> expected = {0, 0, 0.3, -0.3, -0.15, 0.15, 0, 0, -0.2, 0.2};
  REQUIRE(r.dlogits.size() == expected.size());
  for (size_t k = 0; k < expected.size(); ++k) {
    INFO("k = " << k);
    CHECK(r.dlogits[k] == Approx(expected[k]).margin(1e-12));
  }
  // The entropy and KL are reported even at coefficient 0 (see the next test for values).
  CHECK(r.stats.entropy > 0.0);
  CHECK(r.stats.kl > 0.0);
}

TEST_CASE("PPO2 value clip by hand: the larger error and no gradient outside the range",
          "[rl][ppo][ppo_values]") {
  PpoLossConfig c = SurrogateOnly();
  c.value_coef = 0.5;
  c.value_clip = 0.2;
  Sample s;  // advantage 0: no policy term
  SECTION("the clipped error is larger: taken, and constant in V") {
    // V moved from 0 to 0.5, clipped to 0.2; return 1. Plain error (0.5 - 1)^2 = 0.25, clipped
    // (0.2 - 1)^2 = 0.64: the loss takes 0.64, whose V_clipped does not move with V.
    s.old_value = 0.0, s.value = 0.5, s.ret = 1.0;
    const Result r = Loss({s}, c);
    CHECK(r.stats.value_loss == Approx(0.64));
    CHECK(r.stats.loss == Approx(0.5 * 0.64));
    CHECK(r.dvalues[0] == 0.0);
  }
  SECTION("the plain error is larger: taken, with its gradient") {
    // Same move, return 0: plain 0.5^2 = 0.25, clipped 0.2^2 = 0.04. The loss takes 0.25;
    // d/dV = value_coef * 2 * 0.5 = 0.5.
    s.old_value = 0.0, s.value = 0.5, s.ret = 0.0;
    const Result r = Loss({s}, c);
    CHECK(r.stats.value_loss == Approx(0.25));
    CHECK(r.stats.loss == Approx(0.125));
    CHECK(r.dvalues[0] == Approx(0.5));
  }
  SECTION("a move inside the range is the plain error") {
    // V moved by 0.1 < 0.2: both errors are (0.1 - 1)^2 = 0.81; d/dV = 0.5 * 2 * -0.9 = -0.9.
    s.old_value = 0.0, s.value = 0.1, s.ret = 1.0;
    const Result r = Loss({s}, c);
    CHECK(r.stats.value_loss == Approx(0.81));
    CHECK(r.dvalues[0] == Approx(-0.9));
  }
  SECTION("a downward move clipped from below") {
    // V moved from 1 to 0.4, clipped to 0.8; return 1.2. Plain (0.4 - 1.2)^2 = 0.64, clipped
    // (0.8 - 1.2)^2 = 0.16: 0.64 with d/dV = 0.5 * 2 * -0.8 = -0.8.
    s.old_value = 1.0, s.value = 0.4, s.ret = 1.2;
    const Result r = Loss({s}, c);
    CHECK(r.stats.value_loss == Approx(0.64));
    CHECK(r.dvalues[0] == Approx(-0.8));
    // Return 0: plain 0.16, clipped 0.64, taken without a gradient.
    s.ret = 0.0;
    const Result low = Loss({s}, c);
    CHECK(low.stats.value_loss == Approx(0.64));
    CHECK(low.dvalues[0] == 0.0);
  }
  SECTION("without the clip the first case is the plain error") {
    // value_clip 0: (0.5 - 1)^2 = 0.25, d/dV = 0.5 * 2 * -0.5 = -0.5.
    c.value_clip = 0.0;
    s.old_value = 0.0, s.value = 0.5, s.ret = 1.0;
    const Result r = Loss({s}, c);
    CHECK(r.stats.value_loss == Approx(0.25));
    CHECK(r.dvalues[0] == Approx(-0.5));
  }
  SECTION("a batch of two is averaged") {
    // The first two cases: (0.64 + 0.25) / 2 = 0.445; gradients (0, 0.5) / 2.
    Sample a = s, b = s;
    a.value = 0.5, a.ret = 1.0;
    b.value = 0.5, b.ret = 0.0;
    const Result r = Loss({a, b}, c);
    CHECK(r.stats.value_loss == Approx(0.445));
    CHECK(r.dvalues[0] == 0.0);
    CHECK(r.dvalues[1] == Approx(0.25));
  }
}

TEST_CASE("PPO entropy and KL terms by hand", "[rl][ppo][ppo_values]") {
  // Current [1/4, 3/4], behaviour [1/2, 1/2], advantage 0 (no policy term).
  //   H = -(1/4 ln 1/4 + 3/4 ln 3/4) = (1/4)(1.3862944) + (3/4)(0.2876821) = 0.5623351.
  //   KL(behaviour || current) = 1/2 ln(1/2 / 1/4) + 1/2 ln(1/2 / 3/4) = 1/2 ln(4/3) = 0.1438410.
  //   d(-H)/dz_j = p_j (ln p_j + H): (1/4)(-1.3862944 + 0.5623351) = -0.2059898, and +0.2059898.
  //   dKL/dz_j = p_j - q_j = (-1/4, 1/4).
  PpoLossConfig c = SurrogateOnly();
  c.entropy_coef = 0.1;
  c.kl_coef = 0.5;
  Sample s;
  s.logits = kQuarterLogits;
  s.old_log_probs = kHalfLogProbs;
  const Result r = Loss({s}, c);
  CHECK(r.stats.entropy == Approx(0.5623351));
  CHECK(r.stats.kl == Approx(0.1438410));
  CHECK(r.stats.policy_loss == Approx(0.0).margin(1e-15));
  // loss = -0.1 * 0.5623351 + 0.5 * 0.1438410 = -0.0562335 + 0.0719205 = 0.0156870.
  CHECK(r.stats.loss == Approx(0.0156870).epsilon(1e-5));
  // dz_0 = 0.1 * -0.2059898 + 0.5 * -0.25 = -0.1455990; dz_1 the opposite.
  CHECK(r.dlogits[0] == Approx(-0.1455990).epsilon(1e-6));
  CHECK(r.dlogits[1] == Approx(0.1455990).epsilon(1e-6));

  SECTION("entropy alone") {
    c.kl_coef = 0.0;
    const Result e = Loss({s}, c);
    CHECK(e.stats.loss == Approx(-0.05623351));
    CHECK(e.dlogits[0] == Approx(-0.02059898));
    CHECK(e.dlogits[1] == Approx(0.02059898));
  }
  SECTION("KL alone, and the uniform policy's entropy") {
    // Current [1/2, 1/2] against behaviour [1/3, 2/3]: H = ln 2 = 0.6931472;
    // KL = 1/3 ln(2/3) + 2/3 ln(4/3) = -0.1351550 + 0.1917881 = 0.0566330;
    // dKL/dz = (1/2 - 1/3, 1/2 - 2/3) = (1/6, -1/6), times 0.5.
    c.entropy_coef = 0.0;
    Sample u;
    u.logits = kHalfLogits;
    u.old_log_probs = kThirdLogProbs;
    const Result k = Loss({u}, c);
    CHECK(k.stats.entropy == Approx(0.6931472));
    CHECK(k.stats.kl == Approx(0.0566330).epsilon(1e-5));
    CHECK(k.stats.loss == Approx(0.5 * 0.0566330).epsilon(1e-5));
    CHECK(k.dlogits[0] == Approx(0.5 / 6.0));
    CHECK(k.dlogits[1] == Approx(-0.5 / 6.0));
  }
}

TEST_CASE("PPO loss by hand: every term together", "[rl][ppo][ppo_values]") {
  // Sample 1: ratio 0.5, advantage -2 (clipped at 0.8: surrogate -1.6), current [1/4, 3/4],
  // behaviour [1/2, 1/2]; V 0.5 from 0 with return 1 (clipped error 0.64).
  // Sample 2: ratio 1.5, advantage -2 (unclipped: -3), current [1/2, 1/2], behaviour
  // [1/3, 2/3]; V 0.5 from 0 with return 0 (plain error 0.25).
  //   policy = -(-1.6 - 3) / 2 = 2.3;  value = (0.64 + 0.25) / 2 = 0.445;
  //   entropy = (0.5623351 + 0.6931472) / 2 = 0.6277412;  kl = (0.1438410 + 0.0566330) / 2
  //   = 0.1002370;  loss = 2.3 + 0.5 * 0.445 - 0.01 * 0.6277412 + 0.3 * 0.1002370 = 2.5462937.
  PpoLossConfig c;
  c.clip = 0.2, c.value_coef = 0.5, c.value_clip = 0.2, c.entropy_coef = 0.01, c.kl_coef = 0.3;
  Sample a = RatioHalf(-2.0), b = RatioOneAndHalf(-2.0);
  a.value = 0.5, a.ret = 1.0;
  b.value = 0.5, b.ret = 0.0;
  const Result r = Loss({a, b}, c);
  CHECK(r.stats.policy_loss == Approx(2.3));
  CHECK(r.stats.value_loss == Approx(0.445));
  CHECK(r.stats.entropy == Approx(0.6277412));
  CHECK(r.stats.kl == Approx(0.1002370).epsilon(1e-5));
  CHECK(r.stats.loss == Approx(2.5462937).epsilon(1e-6));
  CHECK(r.stats.clip_fraction == 1.0);
  // Sample 2's logit gradient, over 2: policy (1.5, -1.5) (see the first test), entropy 0 at
  // the uniform policy (ln p + H = 0), KL 0.3 * (1/6, -1/6) = (0.05, -0.05): (0.775, -0.775).
  CHECK(r.dlogits[2] == Approx(0.775));
  CHECK(r.dlogits[3] == Approx(-0.775));
  // Sample 1's: no policy gradient (clipped); entropy 0.01 * (-0.2059898) and KL 0.3 * -1/4:
  // -0.0020599 - 0.075 = -0.0770599, over 2: (-0.0385299, 0.0385299).
  CHECK(r.dlogits[0] == Approx(-0.0385299).epsilon(1e-5));
  CHECK(r.dlogits[1] == Approx(0.0385299).epsilon(1e-5));
  CHECK(r.dvalues[0] == 0.0);
  CHECK(r.dvalues[1] == Approx(0.25));
}

TEST_CASE("PPO loss in float agrees with the hand values", "[rl][ppo][ppo_values]") {
  // The lower clip again (ratio 0.5, advantage -2: loss 1.6, no gradient), in float.
  const std::vector<float> logits = {0.0f, std::log(3.0f)};
  const std::vector<float> old_log_probs = {std::log(0.5f), std::log(0.5f)};
  const std::vector<float> values = {0.5f}, old_values = {0.0f}, advantages = {-2.0f},
                           returns = {1.0f};
  const std::vector<int> actions = {0};
  const PpoBatchView<float> view{1,          2,          logits, values, actions, old_log_probs,
                                 old_values, advantages, returns};
  std::vector<float> dz(2), dv(1);
  PpoLossConfig c = SurrogateOnly();
  c.value_coef = 0.5;
  c.value_clip = 0.2;
  const PpoLossStats s = PpoLoss(view, c, std::span<float>(dz), std::span<float>(dv));
  CHECK(s.policy_loss == Approx(1.6).epsilon(1e-6));
  CHECK(s.value_loss == Approx(0.64).epsilon(1e-6));
  CHECK(dz[0] == 0.0f);
  CHECK(dz[1] == 0.0f);
  CHECK(dv[0] == 0.0f);
}
