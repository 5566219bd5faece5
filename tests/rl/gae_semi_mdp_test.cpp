// rl::ComputeGae with per-step discounts (HRL's semi-MDP: an option of k env steps discounts the
// value after it by gamma^k) against a brute-force λ-return reference over the options, on
// random runs with terminations, truncations and a cut end; and the two ways of asking for the
// plain MDP (no discounts, or every discount gamma) agreeing with the reference and each other.
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "mira/core/rng.h"
#include "mira/rl/gae.h"

namespace mira::rl {
namespace {

// One env's run of decisions.
struct Run {
  std::vector<float> rewards, values, next_values, discounts;
  std::vector<StepEnd> ends;
};

// `n` random decisions: options lasting 1..6 env steps (discount gamma^k), rewards in [-1, 1),
// about one episode end in eight (terminated or truncated), the last decision cut or ended.
Run RandomRun(int n, float gamma, uint64_t seed) {
  core::Rng rng(seed);
  Run r;
  for (int t = 0; t < n; ++t) {
    r.rewards.push_back(2.0f * rng.UniformFloat() - 1.0f);
    r.values.push_back(4.0f * rng.UniformFloat() - 2.0f);
    r.next_values.push_back(4.0f * rng.UniformFloat() - 2.0f);
    const int k = static_cast<int>(rng.UniformInt(1, 7));
    r.discounts.push_back(static_cast<float>(std::pow(static_cast<double>(gamma), k)));
    const double u = rng.UniformDouble();
    r.ends.push_back(u < 0.06   ? StepEnd::kTerminated
                     : u < 0.12 ? StepEnd::kTruncated
                                : StepEnd::kNone);
  }
  return r;
}

// The λ-return definition, summed out in full for every decision t of its episode piece
// [t, e] (e: the piece's last decision): with D_l the product of the first l discounts from t
// and B the value after e (0 terminated, next_values[e] truncated or cut), the n-step returns
//   G(n) = Σ_{l<n} D_l r_{t+l} + D_n V(after t+n−1),
// weighted (1−λ)λ^{n−1} for n < m and λ^{m−1} for the full piece (n = m), minus V(s_t).
void Reference(const Run& r, const std::vector<double>& d, double lambda, std::vector<double>& adv,
               std::vector<double>& ret) {
  const int n = static_cast<int>(r.rewards.size());
  adv.assign(n, 0.0);
  ret.assign(n, 0.0);
  for (int t = 0; t < n; ++t) {
    int e = t;
    while (e + 1 < n && r.ends[e] == StepEnd::kNone) ++e;
    const double boot = r.ends[e] == StepEnd::kTerminated ? 0.0 : r.next_values[e];
    const auto value_after = [&](int j) { return j < e ? r.values[j + 1] : boot; };
    const int m = e - t + 1;
    double lambda_return = 0.0;
    for (int steps = 1; steps <= m; ++steps) {
      double g = 0.0, product = 1.0;
      for (int l = 0; l < steps; ++l) {
        g += product * r.rewards[t + l];
        product *= d[t + l];
      }
      g += product * value_after(t + steps - 1);
      const double weight =
          steps < m ? (1.0 - lambda) * std::pow(lambda, steps - 1) : std::pow(lambda, m - 1);
      lambda_return += weight * g;
    }
    adv[t] = lambda_return - r.values[t];
    ret[t] = lambda_return;
  }
}

void Gae(const Run& r, float gamma, float lambda, bool with_discounts, std::vector<float>& adv,
         std::vector<float>& ret) {
  adv.assign(r.rewards.size(), 0.0f);
  ret.assign(r.rewards.size(), 0.0f);
  ComputeGae(r.rewards, r.values, r.next_values, r.ends, gamma, lambda, adv, ret,
             with_discounts ? std::span<const float>(r.discounts) : std::span<const float>());
}

}  // namespace

TEST_CASE("semi-MDP GAE equals the brute-force lambda-return over options", "[baselines][gae]") {
  const float gamma = 0.97f;
  for (const float lambda : {0.0f, 0.9f, 1.0f}) {
    for (uint64_t seed = 1; seed <= 6; ++seed) {
      const Run r = RandomRun(60, gamma, seed);
      std::vector<double> d(r.discounts.begin(), r.discounts.end());
      std::vector<double> ref_adv, ref_ret;
      Reference(r, d, lambda, ref_adv, ref_ret);
      std::vector<float> adv, ret;
      Gae(r, gamma, lambda, true, adv, ret);
      for (size_t t = 0; t < adv.size(); ++t) {
        INFO("lambda " << lambda << " seed " << seed << " step " << t);
        CHECK(adv[t] == Approx(ref_adv[t]).margin(2e-5));
        CHECK(ret[t] == Approx(ref_ret[t]).margin(2e-5));
      }
    }
  }
}

TEST_CASE("GAE without discounts is the plain gamma GAE and equals all-gamma discounts",
          "[baselines][gae]") {
  const float gamma = 0.95f, lambda = 0.8f;
  for (uint64_t seed = 10; seed < 14; ++seed) {
    Run r = RandomRun(50, gamma, seed);
    // The plain MDP: every decision one env step.
    std::vector<double> d(r.rewards.size(), static_cast<double>(gamma));
    std::vector<double> ref_adv, ref_ret;
    Reference(r, d, lambda, ref_adv, ref_ret);
    std::vector<float> plain_adv, plain_ret;
    Gae(r, gamma, lambda, false, plain_adv, plain_ret);
    for (size_t t = 0; t < plain_adv.size(); ++t) {
      INFO("seed " << seed << " step " << t);
      CHECK(plain_adv[t] == Approx(ref_adv[t]).margin(2e-5));
      CHECK(plain_ret[t] == Approx(ref_ret[t]).margin(2e-5));
    }
    // Discounts that are all gamma give the very same floats.
    std::fill(r.discounts.begin(), r.discounts.end(), gamma);
    std::vector<float> adv, ret;
    Gae(r, gamma, lambda, true, adv, ret);
    CHECK(adv == plain_adv);
    CHECK(ret == plain_ret);
  }
}

TEST_CASE("a semi-MDP option discounts the value after it by gamma to its length",
          "[baselines][gae]") {
  // Two decisions of one episode: an option of 3 steps with reward 0.5, then a cut end. With
  // λ = 1 the first advantage is 0.5 + γ^3·(r1 + d1·V_boot) − V0.
  const float gamma = 0.9f;
  const std::vector<float> rewards = {0.5f, 0.25f}, values = {0.3f, -0.2f},
                           next_values = {0.0f, 1.5f};
  const std::vector<StepEnd> ends = {StepEnd::kNone, StepEnd::kNone};
  const std::vector<float> discounts = {gamma * gamma * gamma, gamma * gamma};
  std::vector<float> adv(2), ret(2);
  ComputeGae(rewards, values, next_values, ends, gamma, 1.0f, adv, ret, discounts);
  const double g3 = 0.9 * 0.9 * 0.9, g2 = 0.9 * 0.9;
  CHECK(adv[1] == Approx(0.25 + g2 * 1.5 + 0.2).margin(1e-5));
  CHECK(adv[0] == Approx(0.5 + g3 * (0.25 + g2 * 1.5) - 0.3).margin(1e-5));
  // Terminated after the option: nothing bootstraps, whatever the discount.
  const std::vector<StepEnd> term = {StepEnd::kTerminated, StepEnd::kTruncated};
  ComputeGae(rewards, values, next_values, term, gamma, 0.95f, adv, ret, discounts);
  CHECK(adv[0] == Approx(0.5 - 0.3).margin(1e-6));
  CHECK(adv[1] == Approx(0.25 + g2 * 1.5 + 0.2).margin(1e-5));
}

}  // namespace mira::rl
