#include "mira/rl/ppo_loss.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "mira/core/check.h"

namespace mira::rl {

template <typename T>
PpoLossStats PpoLoss(const PpoBatchView<T>& b, const PpoLossConfig& c, std::span<T> dlogits,
                     std::span<T> dvalues) {
  const int n = b.batch;
  const int a_count = b.num_actions;
  MIRA_CHECK(n > 0 && a_count > 0, "empty minibatch");
  MIRA_CHECK(static_cast<int>(b.logits.size()) == n * a_count &&
                 static_cast<int>(b.old_log_probs.size()) == n * a_count &&
                 static_cast<int>(dlogits.size()) == n * a_count,
             "logit spans must hold batch * num_actions values");
  MIRA_CHECK(static_cast<int>(b.values.size()) == n && static_cast<int>(dvalues.size()) == n &&
                 static_cast<int>(b.actions.size()) == n,
             "per-sample spans must hold batch values");
  MIRA_CHECK(b.normaliser >= 0, "a negative normaliser");
  const int norm = b.normaliser > 0 ? b.normaliser : n;
  const T inv_n = T(1) / T(norm);
  const T eps = static_cast<T>(c.clip);
  PpoLossStats s;
  T log_p[64];
  T p[64];
  MIRA_CHECK(a_count <= 64, "at most 64 actions");
  for (int i = 0; i < n; ++i) {
    const T* z = b.logits.data() + static_cast<size_t>(i) * a_count;
    const T* log_q = b.old_log_probs.data() + static_cast<size_t>(i) * a_count;
    T* dz = dlogits.data() + static_cast<size_t>(i) * a_count;
    // log-softmax, stable.
    T max_z = z[0];
    for (int j = 1; j < a_count; ++j) max_z = std::max(max_z, z[j]);
    T sum = 0;
    for (int j = 0; j < a_count; ++j) sum += std::exp(z[j] - max_z);
    const T log_sum = max_z + std::log(sum);
    T entropy = 0;
    T kl = 0;
    for (int j = 0; j < a_count; ++j) {
      log_p[j] = z[j] - log_sum;
      p[j] = std::exp(log_p[j]);
      entropy -= p[j] * log_p[j];
      kl += std::exp(log_q[j]) * (log_q[j] - log_p[j]);
    }
    const int act = b.actions[i];
    MIRA_CHECK(act >= 0 && act < a_count, "action out of range");
    const T adv = b.advantages[i];
    const T ratio = std::exp(log_p[act] - log_q[act]);
    const T clipped = std::clamp(ratio, T(1) - eps, T(1) + eps);
    const T surr_unclipped = ratio * adv;
    const T surr_clipped = clipped * adv;
    // The unclipped branch carries the gradient when it is the smaller (or they tie); the clipped
    // branch is constant in the logits once the ratio has left the clip range.
    const bool unclipped_active = surr_unclipped <= surr_clipped;
    s.policy_loss -= static_cast<double>(std::min(surr_unclipped, surr_clipped));
    if (std::abs(ratio - T(1)) > eps) s.clip_fraction += 1.0;
    s.entropy += static_cast<double>(entropy);
    s.kl += static_cast<double>(kl);

    const T g_policy = unclipped_active ? -adv * ratio : T(0);  // d(-surr)/d(log p_act)
    const T ent_c = static_cast<T>(c.entropy_coef);
    const T kl_c = static_cast<T>(c.kl_coef);
    for (int j = 0; j < a_count; ++j) {
      // d log p_act / dz_j = [j == act] - p_j;  d(-H)/dz_j = p_j (log p_j + H);
      // dKL/dz_j = p_j - q_j.
      T g = g_policy * ((j == act ? T(1) : T(0)) - p[j]);
      g += ent_c * p[j] * (log_p[j] + entropy);
      g += kl_c * (p[j] - std::exp(log_q[j]));
      dz[j] = g * inv_n;
    }

    // Value loss: squared error, or the larger of the plain and clipped errors (PPO2 style).
    const T v = b.values[i];
    const T ret = b.returns[i];
    const T err = v - ret;
    T value_loss = err * err;
    T dv = T(2) * err;
    if (c.value_clip > 0) {
      const T vc = static_cast<T>(c.value_clip);
      const T v_old = b.old_values[i];
      const T delta = v - v_old;
      const T v_clipped = v_old + std::clamp(delta, -vc, vc);
      const T err_c = v_clipped - ret;
      if (err_c * err_c > value_loss) {
        value_loss = err_c * err_c;
        dv = std::abs(delta) < vc ? T(2) * err_c : T(0);
      }
    }
    s.value_loss += static_cast<double>(value_loss);
    dvalues[i] = static_cast<T>(c.value_coef) * dv * inv_n;
  }
  const double dn = static_cast<double>(norm);
  s.policy_loss /= dn;
  s.value_loss /= dn;
  s.entropy /= dn;
  s.kl /= dn;
  s.clip_fraction /= dn;
  s.loss =
      s.policy_loss + c.value_coef * s.value_loss - c.entropy_coef * s.entropy + c.kl_coef * s.kl;
  return s;
}

template PpoLossStats PpoLoss<float>(const PpoBatchView<float>&, const PpoLossConfig&,
                                     std::span<float>, std::span<float>);
template PpoLossStats PpoLoss<double>(const PpoBatchView<double>&, const PpoLossConfig&,
                                      std::span<double>, std::span<double>);

}  // namespace mira::rl
