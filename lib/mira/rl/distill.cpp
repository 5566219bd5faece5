#include "mira/rl/distill.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "mira/core/check.h"

namespace mira::rl {

template <typename T>
double DistillationLoss(int batch, int num_actions, std::span<const T> logits,
                        std::span<const T> targets, std::span<const uint8_t> mask, double coef,
                        std::span<T> dlogits, int normaliser) {
  const size_t rows = static_cast<size_t>(batch);
  const size_t a = static_cast<size_t>(num_actions);
  MIRA_CHECK(logits.size() >= rows * a && targets.size() >= rows * a && mask.size() >= rows &&
                 dlogits.size() >= rows * a,
             "distillation spans too small");
  if (batch <= 0) return 0.0;
  MIRA_CHECK(normaliser >= 0, "a negative normaliser");
  const double scale = coef / (normaliser > 0 ? normaliser : batch);
  double loss = 0.0;
  std::vector<double> log_pi(a);
  for (size_t i = 0; i < rows; ++i) {
    if (!mask[i]) continue;
    const T* z = logits.data() + i * a;
    const T* p = targets.data() + i * a;
    const double top = static_cast<double>(*std::max_element(z, z + a));
    double sum = 0.0;
    for (size_t k = 0; k < a; ++k) sum += std::exp(static_cast<double>(z[k]) - top);
    const double log_sum = top + std::log(sum);
    double mass = 0.0, h = 0.0;
    for (size_t k = 0; k < a; ++k) {
      log_pi[k] = static_cast<double>(z[k]) - log_sum;
      mass += static_cast<double>(p[k]);
      if (p[k] > 0) h -= static_cast<double>(p[k]) * log_pi[k];
    }
    loss += h;
    T* g = dlogits.data() + i * a;
    for (size_t k = 0; k < a; ++k) {
      g[k] += static_cast<T>(scale * (mass * std::exp(log_pi[k]) - static_cast<double>(p[k])));
    }
  }
  return loss * scale;
}

template double DistillationLoss<float>(int, int, std::span<const float>, std::span<const float>,
                                        std::span<const uint8_t>, double, std::span<float>, int);
template double DistillationLoss<double>(int, int, std::span<const double>, std::span<const double>,
                                         std::span<const uint8_t>, double, std::span<double>, int);

}  // namespace mira::rl
