// DistillationLoss: the value against a slow double-precision reference, the logit gradient
// against central finite differences (unnormalised targets and masked rows included), masking,
// the coefficient, accumulation into dlogits, and float/double agreement.
#include "mira/rl/distill.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "mira/core/rng.h"

namespace mira::rl {
namespace {

// One random problem: logits in [-3, 3), targets non-negative and not summing to one (some
// entries exactly zero), about a third of the rows masked out.
struct Problem {
  int batch = 0;
  int actions = 0;
  std::vector<double> logits, targets;
  std::vector<uint8_t> mask;
};

Problem RandomProblem(int batch, int actions, uint64_t seed) {
  core::Rng rng(seed);
  Problem p;
  p.batch = batch;
  p.actions = actions;
  for (int i = 0; i < batch * actions; ++i) {
    p.logits.push_back(6.0 * rng.UniformDouble() - 3.0);
    p.targets.push_back(rng.UniformDouble() < 0.25 ? 0.0 : 2.0 * rng.UniformDouble());
  }
  for (int i = 0; i < batch; ++i) p.mask.push_back(rng.UniformDouble() < 0.35 ? 0 : 1);
  p.mask[0] = 1;  // at least one row of each kind (and row 0 always live)
  if (batch > 1) p.mask[1] = 0;
  return p;
}

// coef / batch * sum over unmasked rows of -sum_a p_a log softmax(z)_a, spelled out naively.
double ReferenceLoss(const Problem& p, double coef) {
  double total = 0.0;
  for (int i = 0; i < p.batch; ++i) {
    if (!p.mask[i]) continue;
    double denom = 0.0;
    for (int k = 0; k < p.actions; ++k) denom += std::exp(p.logits[i * p.actions + k]);
    for (int k = 0; k < p.actions; ++k) {
      const double pi = std::exp(p.logits[i * p.actions + k]) / denom;
      total -= p.targets[i * p.actions + k] * std::log(pi);
    }
  }
  return coef * total / p.batch;
}

// The loss and gradient of `p` (double), the gradient added to zeros.
double Loss(const Problem& p, double coef, std::vector<double>& grad) {
  grad.assign(p.logits.size(), 0.0);
  return DistillationLoss<double>(p.batch, p.actions, p.logits, p.targets, p.mask, coef, grad);
}

}  // namespace

TEST_CASE("distillation loss equals the cross-entropy reference", "[rl][distill]") {
  for (uint64_t seed : {1u, 2u, 3u}) {
    const Problem p = RandomProblem(13, 7, seed);
    std::vector<double> grad;
    for (double coef : {1.0, 0.3}) {
      INFO("seed " << seed << " coef " << coef);
      CHECK(Loss(p, coef, grad) == Approx(ReferenceLoss(p, coef)).epsilon(1e-12));
    }
  }
  // Large logits: the same as the shifted ones (softmax is shift-invariant), and finite.
  Problem p = RandomProblem(5, 4, 9);
  const double reference = ReferenceLoss(p, 1.0);
  for (double& z : p.logits) z += 800.0;
  std::vector<double> grad;
  const double shifted = Loss(p, 1.0, grad);
  CHECK(std::isfinite(shifted));
  CHECK(shifted == Approx(reference).epsilon(1e-10));
  for (double g : grad) CHECK(std::isfinite(g));
}

TEST_CASE("distillation gradient matches central finite differences", "[rl][distill]") {
  for (uint64_t seed : {11u, 12u}) {
    Problem p = RandomProblem(9, 6, seed);
    const double coef = 1.7;
    std::vector<double> grad;
    Loss(p, coef, grad);
    std::vector<double> scratch;
    const double h = 1e-6;
    for (size_t k = 0; k < p.logits.size(); ++k) {
      const double saved = p.logits[k];
      p.logits[k] = saved + h;
      const double up = Loss(p, coef, scratch);
      p.logits[k] = saved - h;
      const double down = Loss(p, coef, scratch);
      p.logits[k] = saved;
      INFO("seed " << seed << " row " << k / p.actions << " action " << k % p.actions);
      CHECK(grad[k] == Approx((up - down) / (2 * h)).margin(1e-8));
    }
    // Each row's gradient (sum p) pi - p sums to zero, normalised target or not.
    for (int i = 0; i < p.batch; ++i) {
      double sum = 0.0;
      for (int k = 0; k < p.actions; ++k) sum += grad[i * p.actions + k];
      CHECK(sum == Approx(0.0).margin(1e-12));
    }
  }
}

TEST_CASE("masked distillation rows add nothing but count in the mean", "[rl][distill]") {
  Problem p = RandomProblem(8, 5, 21);
  std::vector<double> grad;
  const double loss = Loss(p, 1.0, grad);
  // Whatever a masked row holds changes neither the loss nor any gradient.
  Problem garbage = p;
  for (int i = 0; i < p.batch; ++i) {
    if (p.mask[i]) continue;
    for (int k = 0; k < p.actions; ++k) {
      garbage.logits[i * p.actions + k] = 1e4 * (k + 1);
      garbage.targets[i * p.actions + k] = 1e3;
    }
  }
  std::vector<double> garbage_grad;
  CHECK(Loss(garbage, 1.0, garbage_grad) == loss);
  CHECK(garbage_grad == grad);
  for (int i = 0; i < p.batch; ++i) {
    if (p.mask[i]) continue;
    for (int k = 0; k < p.actions; ++k) CHECK(grad[i * p.actions + k] == 0.0);
  }

  // One live row among four: a quarter of its loss and gradient alone.
  Problem one = RandomProblem(1, 5, 22);
  std::vector<double> one_grad;
  const double one_loss = Loss(one, 1.0, one_grad);
  REQUIRE(one_loss > 0.0);
  Problem padded = one;
  padded.batch = 4;
  padded.mask = {1, 0, 0, 0};
  for (int i = 1; i < 4; ++i) {
    for (int k = 0; k < 5; ++k) {
      padded.logits.push_back(0.5 * k);
      padded.targets.push_back(0.2);
    }
  }
  std::vector<double> padded_grad;
  CHECK(Loss(padded, 1.0, padded_grad) == Approx(one_loss / 4).epsilon(1e-14));
  for (int k = 0; k < 5; ++k) CHECK(padded_grad[k] == Approx(one_grad[k] / 4).epsilon(1e-14));

  // Every row masked: nothing at all.
  Problem none = p;
  std::fill(none.mask.begin(), none.mask.end(), 0);
  std::vector<double> none_grad;
  CHECK(Loss(none, 1.0, none_grad) == 0.0);
  for (double g : none_grad) CHECK(g == 0.0);
}

TEST_CASE("distillation loss and gradient scale linearly with the coefficient", "[rl][distill]") {
  const Problem p = RandomProblem(10, 7, 31);
  std::vector<double> g1, g3, g0;
  const double l1 = Loss(p, 1.0, g1);
  const double l3 = Loss(p, 3.25, g3);
  REQUIRE(l1 > 0.0);
  CHECK(l3 == Approx(3.25 * l1).epsilon(1e-13));
  for (size_t k = 0; k < g1.size(); ++k) CHECK(g3[k] == Approx(3.25 * g1[k]).margin(1e-15));
  CHECK(Loss(p, 0.0, g0) == 0.0);
  for (double g : g0) CHECK(g == 0.0);
}

TEST_CASE("distillation adds its gradient to dlogits instead of overwriting them",
          "[rl][distill]") {
  const Problem p = RandomProblem(6, 7, 41);
  std::vector<double> fresh;
  const double loss = Loss(p, 0.8, fresh);
  core::Rng rng(42);
  std::vector<double> existing(p.logits.size());
  for (double& v : existing) v = 4.0 * rng.UniformDouble() - 2.0;
  std::vector<double> accumulated = existing;
  CHECK(DistillationLoss<double>(p.batch, p.actions, p.logits, p.targets, p.mask, 0.8,
                                 accumulated) == loss);
  for (size_t k = 0; k < existing.size(); ++k) {
    INFO("row " << k / p.actions << " action " << k % p.actions);
    CHECK(accumulated[k] == existing[k] + fresh[k]);
  }
}

TEST_CASE("float and double distillation agree", "[rl][distill]") {
  const Problem p = RandomProblem(16, 7, 51);
  std::vector<float> logits(p.logits.begin(), p.logits.end());
  std::vector<float> targets(p.targets.begin(), p.targets.end());
  // The double problem on exactly the float inputs.
  Problem exact = p;
  exact.logits.assign(logits.begin(), logits.end());
  exact.targets.assign(targets.begin(), targets.end());
  std::vector<double> grad;
  const double loss = Loss(exact, 1.3, grad);
  std::vector<float> grad_f(logits.size(), 0.0f);
  const double loss_f = DistillationLoss<float>(p.batch, p.actions, logits, targets, p.mask, 1.3,
                                                std::span<float>(grad_f));
  CHECK(loss_f == Approx(loss).epsilon(1e-6));
  for (size_t k = 0; k < grad.size(); ++k) CHECK(grad_f[k] == Approx(grad[k]).margin(1e-6));
}

TEST_CASE("distillation over parts of a minibatch with its size as normaliser adds up to the whole",
          "[rl][distill]") {
  const Problem p = RandomProblem(12, 5, 21);
  std::vector<double> whole_grad;
  const double whole = Loss(p, 0.7, whole_grad);
  const size_t a = static_cast<size_t>(p.actions);
  std::vector<double> grad(p.logits.size(), 0.0);
  const std::span<const double> z(p.logits), t(p.targets);
  const std::span<const uint8_t> m(p.mask);
  const std::span<double> gs(grad);
  const double first = DistillationLoss<double>(5, p.actions, z.first(5 * a), t.first(5 * a),
                                                m.first(5), 0.7, gs.first(5 * a), p.batch);
  const double second = DistillationLoss<double>(7, p.actions, z.subspan(5 * a), t.subspan(5 * a),
                                                 m.subspan(5), 0.7, gs.subspan(5 * a), p.batch);
  CHECK(first + second == Approx(whole).epsilon(1e-12));
  for (size_t k = 0; k < grad.size(); ++k) CHECK(grad[k] == Approx(whole_grad[k]).epsilon(1e-12));
}

}  // namespace mira::rl
