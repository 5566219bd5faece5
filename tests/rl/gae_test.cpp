// GAE against its definition: A_t = sum_k (gamma lambda)^k delta_{t+k} within the episode.
#include "mira/rl/gae.h"

#include <catch2/catch.hpp>
#include <vector>

#include "mira/core/rng.h"

using mira::rl::ComputeGae;
using mira::rl::StepEnd;

namespace {

// The slow reference: every advantage summed from its definition.
std::vector<double> ReferenceGae(const std::vector<float>& r, const std::vector<float>& v,
                                 const std::vector<float>& next_v, const std::vector<StepEnd>& e,
                                 double gamma, double lambda) {
  const size_t n = r.size();
  std::vector<double> adv(n);
  for (size_t t = 0; t < n; ++t) {
    double sum = 0, weight = 1;
    for (size_t k = t; k < n; ++k) {
      double next = 0;
      bool last = false;
      if (e[k] == StepEnd::kTerminated) {
        next = 0, last = true;
      } else if (e[k] == StepEnd::kTruncated) {
        next = next_v[k], last = true;
      } else if (k + 1 == n) {
        next = next_v[k], last = true;
      } else {
        next = v[k + 1];
      }
      sum += weight * (r[k] + gamma * next - v[k]);
      weight *= gamma * lambda;
      if (last) break;
    }
    adv[t] = sum;
  }
  return adv;
}

}  // namespace

TEST_CASE("GAE matches the definition across terminations, truncations and a cut run",
          "[rl][gae]") {
  mira::core::Rng rng(5);
  const size_t n = 200;
  std::vector<float> r(n), v(n), next_v(n), adv(n), ret(n);
  std::vector<StepEnd> e(n, StepEnd::kNone);
  for (size_t i = 0; i < n; ++i) {
    r[i] = rng.UniformDouble() < 0.1 ? static_cast<float>(rng.UniformDouble()) : 0.0f;
    v[i] = static_cast<float>(rng.UniformDouble());
    next_v[i] = static_cast<float>(rng.UniformDouble());
    const double u = rng.UniformDouble();
    if (u < 0.04)
      e[i] = StepEnd::kTerminated;
    else if (u < 0.07)
      e[i] = StepEnd::kTruncated;
  }
  for (double gamma : {0.99, 0.9}) {
    for (double lambda : {0.95, 1.0, 0.0}) {
      ComputeGae(r, v, next_v, e, static_cast<float>(gamma), static_cast<float>(lambda), adv, ret);
      const auto ref = ReferenceGae(r, v, next_v, e, gamma, lambda);
      for (size_t i = 0; i < n; ++i) {
        REQUIRE(adv[i] == Approx(ref[i]).margin(1e-4));
        REQUIRE(ret[i] == Approx(ref[i] + v[i]).margin(1e-4));
      }
    }
  }
}

TEST_CASE("a terminal step bootstraps nothing and a truncated one bootstraps its final value",
          "[rl][gae]") {
  std::vector<float> r = {0, 1}, v = {0.5f, 0.25f}, next_v = {9, 0.75f}, adv(2), ret(2);
  std::vector<StepEnd> terminated = {StepEnd::kNone, StepEnd::kTerminated};
  ComputeGae(r, v, next_v, terminated, 0.5f, 1.0f, adv, ret);
  CHECK(adv[1] == Approx(1 - 0.25));
  CHECK(adv[0] == Approx(0 + 0.5 * 0.25 - 0.5 + 0.5 * adv[1]));
  std::vector<StepEnd> truncated = {StepEnd::kNone, StepEnd::kTruncated};
  ComputeGae(r, v, next_v, truncated, 0.5f, 1.0f, adv, ret);
  CHECK(adv[1] == Approx(1 + 0.5 * 0.75 - 0.25));
}
