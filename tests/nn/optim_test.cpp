// Adam against a hand-computed reference, gradient-norm clipping and learning-rate schedules.
#include "mira/nn/optim.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "mira/core/error.h"

namespace {

using mira::nn::AdamT;
using mira::nn::LrSchedule;

// Three Adam steps (lr 0.01, betas 0.9/0.999, eps 1e-8) worked out by hand from the update
// rule in optim.h. Step 1 is p - lr * g / (|g| + eps), i.e. 1 - 0.01 * 0.1 / (0.1 + 1e-8).
const std::vector<std::vector<double>> kGrads = {
    {0.1, -0.2, 0.3}, {0.05, 0.1, -0.3}, {-0.2, 0.0, 0.1}};
const std::vector<std::vector<double>> kExpected = {
    {0.9900000009999999, -1.9900000005, 0.4900000003333333},
    {0.980678205791187, -1.9873366302718676, 0.4905263161052631},
    {0.9827417759072247, -1.9852778373955522, 0.48945571203652366}};

TEST_CASE("Adam matches a hand-computed reference for three steps", "[nn]") {
  AdamT<double> adam(3);
  std::vector<double> p = {1.0, -2.0, 0.5};
  for (size_t t = 0; t < kGrads.size(); ++t) {
    adam.Step(p, kGrads[t], 0.01);
    for (size_t i = 0; i < p.size(); ++i) CHECK(p[i] == Approx(kExpected[t][i]).epsilon(1e-14));
  }
  CHECK(adam.step_count() == 3);

  // The float optimiser follows the same path to float precision.
  AdamT<float> adam_f(3);
  std::vector<float> pf = {1.0f, -2.0f, 0.5f};
  for (size_t t = 0; t < kGrads.size(); ++t) {
    const std::vector<float> g(kGrads[t].begin(), kGrads[t].end());
    adam_f.Step(pf, g, 0.01);
  }
  for (size_t i = 0; i < pf.size(); ++i) CHECK(pf[i] == Approx(kExpected[2][i]).epsilon(1e-6));
}

TEST_CASE("Adam's eps is configurable and enters after the bias-corrected sqrt(v)", "[nn]") {
  AdamT<double> adam(1, {0.9, 0.999, 0.1});
  std::vector<double> p = {0.0};
  const std::vector<double> g = {0.1};
  adam.Step(p, g, 1.0);
  CHECK(p[0] == Approx(-0.1 / (0.1 + 0.1)).epsilon(1e-14));
}

TEST_CASE("Adam state survives Save/Load and refuses another parameter count", "[nn]") {
  AdamT<double> a(3), b(3);
  std::vector<double> pa = {1.0, -2.0, 0.5};
  a.Step(pa, kGrads[0], 0.01);
  b.Load(a.Save());
  CHECK(b.step_count() == 1);
  std::vector<double> pb = pa;
  a.Step(pa, kGrads[1], 0.01);
  b.Step(pb, kGrads[1], 0.01);
  CHECK(pa == pb);

  AdamT<double> other(4);
  CHECK_THROWS_WITH(other.Load(a.Save()), Catch::Contains("3 parameters"));
  std::string corrupt = a.Save();
  corrupt[20] ^= 1;
  CHECK_THROWS_AS(b.Load(corrupt), mira::core::RuntimeError);
  CHECK_THROWS_WITH(b.Load("not a blob at all"), Catch::Contains("missing the tag"));
}

TEST_CASE("ClipFactor scales a norm above max_norm to it and leaves others alone", "[nn]") {
  // Gradients (3, 4): norm 5; clipped to 0.5 they keep their direction.
  const double f = mira::nn::ClipFactor(5.0, 0.5);
  CHECK(f == Approx(0.5 / (5.0 + 1e-6)));
  CHECK(std::hypot(3.0 * f, 4.0 * f) == Approx(0.5).epsilon(1e-5));
  CHECK(mira::nn::ClipFactor(0.5, 1.0) == 1.0);   // below max_norm: untouched
  CHECK(mira::nn::ClipFactor(1.0, 1.0) == 1.0);   // at it too
  CHECK(mira::nn::ClipFactor(50.0, 0.0) == 1.0);  // 0 disables clipping
}

TEST_CASE("GradSquares does not depend on where the buffer lies in memory", "[nn]") {
  std::vector<float> storage(1001);
  for (size_t i = 0; i < storage.size(); ++i) storage[i] = std::sin(static_cast<float>(i));
  std::vector<float> shifted(storage.size() + 1);
  std::copy(storage.begin(), storage.end(), shifted.begin() + 1);
  const double a = mira::nn::GradSquares<float>(storage);
  const double b = mira::nn::GradSquares<float>(std::span<const float>(shifted).subspan(1));
  CHECK(a == b);  // bit for bit
  double ref = 0;
  for (float x : storage) ref += static_cast<double>(x) * x;
  CHECK(a == Approx(ref).epsilon(1e-12));
}

TEST_CASE("Linear learning-rate decay reaches its final value after N updates", "[nn]") {
  const LrSchedule s = LrSchedule::Linear(1e-3, 1e-4, 100);
  CHECK(s.At(0) == Approx(1e-3));
  CHECK(s.At(50) == Approx(5.5e-4));
  CHECK(s.At(99) == Approx(1e-3 - 0.99 * 9e-4));
  CHECK(s.At(100) == Approx(1e-4));
  CHECK(s.At(1000) == Approx(1e-4));
  const LrSchedule c = LrSchedule::Constant(3e-4);
  CHECK(c.At(0) == 3e-4);
  CHECK(c.At(123456) == 3e-4);
}

}  // namespace

TEST_CASE("Adam's step taken by ranges gives Step's result bit for bit", "[nn]") {
  // 1000 parameters (not a multiple of the alignment), split at aligned points, four steps.
  constexpr int n = 1000;
  mira::nn::AdamT<float> whole(n), split(n);
  std::vector<float> pw(n), ps(n), g(n);
  for (int i = 0; i < n; ++i) pw[i] = ps[i] = std::sin(0.1f * static_cast<float>(i));
  constexpr size_t kAlign = mira::nn::AdamT<float>::kUpdateAlign;
  for (int step = 0; step < 4; ++step) {
    for (int i = 0; i < n; ++i) g[i] = std::cos(0.37f * static_cast<float>(i * (step + 1)));
    whole.Step(pw, g, 1e-3);
    split.Advance();
    const std::vector<size_t> cuts = {0, 7 * kAlign, 8 * kAlign, 40 * kAlign, n};
    for (size_t c = cuts.size() - 1; c > 0; --c) split.Update(ps, g, 1e-3, cuts[c - 1], cuts[c]);
    for (int i = 0; i < n; ++i) REQUIRE(ps[i] == pw[i]);
  }
  CHECK(split.step_count() == whole.step_count());
  CHECK_THROWS(split.Update(ps, g, 1e-3, 3, 20));                     // not at an aligned start
  CHECK_THROWS(split.Update(ps, g, 1e-3, 0, n + 1));                  // past the end
  CHECK_THROWS(mira::nn::AdamT<float>(n).Update(ps, g, 1e-3, 0, n));  // before Advance
}

TEST_CASE("GradSquares adds up over parts", "[nn]") {
  std::vector<float> g(203);
  for (size_t i = 0; i < g.size(); ++i) g[i] = 0.01f * static_cast<float>(i) - 1.0f;
  const double all = mira::nn::GradSquares<float>(g);
  const std::span<const float> s(g);
  CHECK(mira::nn::GradSquares<float>(s.first(96)) + mira::nn::GradSquares<float>(s.subspan(96)) ==
        Approx(all).epsilon(1e-12));
}
