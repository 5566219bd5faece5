// The categorical distribution: log-softmax, entropy, their backward passes against finite
// differences, and sampling frequencies against the probabilities.
#include "mira/nn/distributions.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include "nn/grad_check.h"

namespace {

using mira::core::Rng;
using mira::nn::testing::Dot;
using mira::nn::testing::MaxRelativeError;
using mira::nn::testing::NumericGradient;
using mira::nn::testing::Uniform;

TEST_CASE("LogSoftmax normalises each row and stays finite for huge logits", "[nn]") {
  const std::vector<double> logits = {1.0, 2.0, 3.0, 1000.0, 1001.0, 999.0};
  std::vector<double> lp(logits.size());
  mira::nn::LogSoftmax<double>(logits, 3, lp);
  for (int r = 0; r < 2; ++r) {
    double total = 0;
    for (int j = 0; j < 3; ++j) total += std::exp(lp[r * 3 + j]);
    CHECK(total == Approx(1.0).epsilon(1e-12));  // lp near -1000 carries ulp(1000) ~ 1e-13
  }
  const double norm = std::log(std::exp(1.0) + std::exp(2.0) + std::exp(3.0));
  CHECK(lp[0] == Approx(1.0 - norm).epsilon(1e-14));
  // Shift invariance: the second row is the first shifted by 998 and permuted.
  CHECK(lp[4] == Approx(lp[2]).epsilon(1e-12));
  CHECK(lp[5] == Approx(lp[0]).epsilon(1e-12));
}

TEST_CASE("LogSoftmax and Entropy backward passes match finite differences", "[nn]") {
  Rng rng(11);
  const int actions = 5, rows = 3;
  std::vector<double> logits = Uniform(rows * actions, -2, 2, rng);
  const std::vector<double> g_lp = Uniform(logits.size(), -1, 1, rng);
  const std::vector<double> g_h = Uniform(rows, -1, 1, rng);
  std::vector<double> lp(logits.size()), h(rows);
  auto loss = [&] {
    mira::nn::LogSoftmax<double>(logits, actions, lp);
    mira::nn::Entropy<double>(lp, actions, h);
    return Dot(g_lp, lp) + Dot(g_h, h);
  };
  loss();
  std::vector<double> dlogits(logits.size(), 0.5);
  mira::nn::LogSoftmaxBackward<double>(lp, g_lp, actions, dlogits);
  mira::nn::EntropyBackward<double>(lp, g_h, actions, dlogits);
  for (double& d : dlogits) d -= 0.5;  // the backward passes add
  CHECK(MaxRelativeError(dlogits, NumericGradient(logits, loss)) < 1e-6);
}

TEST_CASE("Entropy is log(A) for a uniform row, near 0 for a peaked one, and ignores p = 0",
          "[nn]") {
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<double> logits = {0, 0, 0, 0, 50, 0, 0, 0, 0, 0, -inf, -inf};
  std::vector<double> lp(logits.size()), h(3);
  mira::nn::LogSoftmax<double>(logits, 4, lp);
  mira::nn::Entropy<double>(lp, 4, h);
  CHECK(h[0] == Approx(std::log(4.0)).epsilon(1e-14));
  CHECK(h[1] < 1e-18);
  CHECK(h[2] == Approx(std::log(2.0)).epsilon(1e-14));
}

TEST_CASE("SampleCategorical draws with the row's probabilities (chi-square, fixed seed)", "[nn]") {
  const std::vector<float> p = {0.1f, 0.2f, 0.3f, 0.4f, 0.0f};
  std::vector<float> logits(p.size()), lp(p.size());
  for (size_t j = 0; j < p.size(); ++j) logits[j] = std::log(p[j]);  // log 0 = -inf
  mira::nn::LogSoftmax<float>(logits, static_cast<int>(p.size()), lp);
  Rng rng(12);
  const int n = 40000;
  std::vector<int> counts(p.size(), 0);
  for (int i = 0; i < n; ++i) ++counts[mira::nn::SampleCategorical<float>(lp, rng)];
  CHECK(counts[4] == 0);  // impossible actions are never drawn
  double chi2 = 0;
  for (int j = 0; j < 4; ++j) {
    const double expected = n * p[j];
    chi2 += (counts[j] - expected) * (counts[j] - expected) / expected;
  }
  // 3 degrees of freedom: P(chi2 > 16.27) = 0.001.
  CHECK(chi2 < 16.27);
}

TEST_CASE("SampleCategorical uses exactly one uniform draw per sample", "[nn]") {
  const std::vector<double> lp = {std::log(0.5), std::log(0.5)};
  Rng a(13), b(13);
  for (int i = 0; i < 10; ++i) {
    const double u = b.UniformDouble();
    CHECK(mira::nn::SampleCategorical<double>(lp, a) == (u < 0.5 ? 0 : 1));
  }
  CHECK(a == b);
}

TEST_CASE("Argmax returns the first largest value", "[nn]") {
  const std::vector<float> v = {1.0f, 3.0f, 2.0f, 3.0f};
  CHECK(mira::nn::Argmax<float>(v) == 1);
}

}  // namespace
