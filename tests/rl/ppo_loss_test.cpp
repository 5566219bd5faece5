// The PPO loss gradient with respect to logits and values, against central finite differences
// in double precision, on both sides of the clip and with every term switched on.
#include "mira/rl/ppo_loss.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "mira/core/rng.h"

using mira::rl::PpoBatchView;
using mira::rl::PpoLoss;
using mira::rl::PpoLossConfig;

namespace {

struct Batch {
  int n, a;
  std::vector<double> logits, values, old_log_probs, old_values, advantages, returns;
  std::vector<int> actions;
  PpoBatchView<double> View() const {
    return {n, a, logits, values, actions, old_log_probs, old_values, advantages, returns};
  }
};

Batch RandomBatch(int n, int a, uint64_t seed) {
  mira::core::Rng rng(seed);
  Batch b{n, a, {}, {}, {}, {}, {}, {}, {}};
  for (int i = 0; i < n; ++i) {
    std::vector<double> z(a);
    double sum = 0;
    for (int j = 0; j < a; ++j) {
      b.logits.push_back(2 * rng.UniformDouble() - 1);
      z[j] = b.logits.back() + 0.6 * (rng.UniformDouble() - 0.5);  // behaviour nearby
      sum += std::exp(z[j]);
    }
    for (int j = 0; j < a; ++j) b.old_log_probs.push_back(z[j] - std::log(sum));
    b.actions.push_back(static_cast<int>(rng.UniformInt(0, a)));
    b.values.push_back(rng.UniformDouble());
    b.old_values.push_back(b.values.back() + 0.4 * (rng.UniformDouble() - 0.5));
    b.advantages.push_back(2 * rng.UniformDouble() - 1);
    b.returns.push_back(rng.UniformDouble() * 1.5);
  }
  return b;
}

void CheckGradients(const PpoLossConfig& config, uint64_t seed) {
  Batch b = RandomBatch(24, 7, seed);
  std::vector<double> dz(b.logits.size()), dv(b.values.size());
  PpoLoss(b.View(), config, std::span<double>(dz), std::span<double>(dv));
  std::vector<double> scratch_z(dz.size()), scratch_v(dv.size());
  const auto loss_at = [&](const Batch& x) {
    return PpoLoss(x.View(), config, std::span<double>(scratch_z), std::span<double>(scratch_v))
        .loss;
  };
  const double h = 1e-6;
  int checked = 0;
  for (size_t k = 0; k < b.logits.size(); ++k) {
    Batch plus = b, minus = b;
    plus.logits[k] += h;
    minus.logits[k] -= h;
    const double fd = (loss_at(plus) - loss_at(minus)) / (2 * h);
    // Skip the rare sample whose ratio sits within h of a clip edge (a kink).
    const double mid = loss_at(b);
    if (std::abs((loss_at(plus) - mid) - (mid - loss_at(minus))) > 1e-9) continue;
    CHECK(dz[k] == Approx(fd).margin(1e-7));
    ++checked;
  }
  for (size_t k = 0; k < b.values.size(); ++k) {
    Batch plus = b, minus = b;
    plus.values[k] += h;
    minus.values[k] -= h;
    const double fd = (loss_at(plus) - loss_at(minus)) / (2 * h);
    CHECK(dv[k] == Approx(fd).margin(1e-7));
  }
  CHECK(checked > static_cast<int>(b.logits.size()) * 9 / 10);
}

}  // namespace

TEST_CASE("PPO loss gradient matches finite differences: surrogate only", "[rl][ppo]") {
  PpoLossConfig c;
  c.clip = 0.2, c.value_coef = 0, c.entropy_coef = 0, c.kl_coef = 0;
  CheckGradients(c, 1);
}

TEST_CASE("PPO loss gradient matches finite differences: every term, clipped value", "[rl][ppo]") {
  PpoLossConfig c;
  c.clip = 0.1, c.value_coef = 0.5, c.value_clip = 0.1, c.entropy_coef = 0.05, c.kl_coef = 0.3;
  for (uint64_t seed : {2, 3, 4}) CheckGradients(c, seed);
}

TEST_CASE("PPO statistics: ratio one gives no clipping and zero KL", "[rl][ppo]") {
  Batch b = RandomBatch(8, 4, 9);
  // Behaviour = current policy.
  for (int i = 0; i < b.n; ++i) {
    double max_z = -1e9, sum = 0;
    for (int j = 0; j < b.a; ++j) max_z = std::max(max_z, b.logits[i * b.a + j]);
    for (int j = 0; j < b.a; ++j) sum += std::exp(b.logits[i * b.a + j] - max_z);
    for (int j = 0; j < b.a; ++j) {
      b.old_log_probs[i * b.a + j] = b.logits[i * b.a + j] - max_z - std::log(sum);
    }
  }
  std::vector<double> dz(b.logits.size()), dv(b.values.size());
  PpoLossConfig c;
  const auto s = PpoLoss(b.View(), c, std::span<double>(dz), std::span<double>(dv));
  CHECK(s.clip_fraction == 0.0);
  CHECK(s.kl == Approx(0.0).margin(1e-12));
  double mean_adv = 0;
  for (double a : b.advantages) mean_adv += a;
  CHECK(s.policy_loss == Approx(-mean_adv / b.n));
  CHECK(s.entropy > 0);
  CHECK(s.entropy <= std::log(4.0) + 1e-12);
}

TEST_CASE("PPO loss over parts of a minibatch with its size as normaliser adds up to the whole",
          "[rl][ppo]") {
  PpoLossConfig config;
  config.entropy_coef = 0.01, config.kl_coef = 0.3, config.value_clip = 0.2;
  const Batch b = RandomBatch(24, 7, 11);
  std::vector<double> dz(b.logits.size()), dv(b.values.size());
  const auto whole = PpoLoss(b.View(), config, std::span<double>(dz), std::span<double>(dv));
  // normaliser = batch is the default.
  PpoBatchView<double> same = b.View();
  same.normaliser = b.n;
  std::vector<double> dz2(dz.size()), dv2(dv.size());
  CHECK(PpoLoss(same, config, std::span<double>(dz2), std::span<double>(dv2)).loss == whole.loss);
  CHECK(dz2 == dz);
  // Rows 0-9 and 10-23, each divided by 24.
  const auto part = [&](int lo, int hi, std::span<double> pz, std::span<double> pv) {
    const PpoBatchView<double> v = b.View();
    const size_t a = static_cast<size_t>(b.a);
    PpoBatchView<double> p{hi - lo,
                           b.a,
                           v.logits.subspan(lo * a, (hi - lo) * a),
                           v.values.subspan(lo, hi - lo),
                           v.actions.subspan(lo, hi - lo),
                           v.old_log_probs.subspan(lo * a, (hi - lo) * a),
                           v.old_values.subspan(lo, hi - lo),
                           v.advantages.subspan(lo, hi - lo),
                           v.returns.subspan(lo, hi - lo),
                           b.n};
    return PpoLoss(p, config, pz.subspan(lo * a, (hi - lo) * a), pv.subspan(lo, hi - lo));
  };
  std::vector<double> pz(dz.size()), pv(dv.size());
  const auto first = part(0, 10, pz, pv);
  const auto second = part(10, 24, pz, pv);
  CHECK(first.loss + second.loss == Approx(whole.loss).epsilon(1e-12));
  CHECK(first.kl + second.kl == Approx(whole.kl).epsilon(1e-12));
  CHECK(first.entropy + second.entropy == Approx(whole.entropy).epsilon(1e-12));
  CHECK(first.clip_fraction + second.clip_fraction == Approx(whole.clip_fraction).epsilon(1e-12));
  CHECK(first.value_loss + second.value_loss == Approx(whole.value_loss).epsilon(1e-12));
  for (size_t k = 0; k < dz.size(); ++k) CHECK(pz[k] == Approx(dz[k]).epsilon(1e-12));
  for (size_t k = 0; k < dv.size(); ++k) CHECK(pv[k] == Approx(dv[k]).epsilon(1e-12));
}
