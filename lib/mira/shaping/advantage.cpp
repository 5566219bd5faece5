#include "mira/shaping/advantage.h"

#include <algorithm>
#include <cmath>

#include "mira/core/check.h"

namespace mira::shaping {

ShapingStats ShapeAdvantages(std::span<float> advantages, std::span<const float> u,
                             const ShapingWeights& weights, double adv_floor) {
  MIRA_CHECK(advantages.size() == u.size(), "ShapeAdvantages: advantages and U differ in length");
  ShapingStats st;
  double abs_sum = 0.0, u_sum = 0.0;
  size_t nonzero = 0;
  for (size_t t = 0; t < advantages.size(); ++t) {
    abs_sum += std::fabs(advantages[t]);
    u_sum += u[t];
    nonzero += u[t] > 0.0f ? 1 : 0;
  }
  const double n = static_cast<double>(std::max<size_t>(1, advantages.size()));
  st.adv_abs_mean = abs_sum / n;
  st.u_mean = u_sum / n;
  st.u_nonzero_frac = static_cast<double>(nonzero) / n;
  st.scale = std::max(st.adv_abs_mean, adv_floor);
  const float eta = static_cast<float>(weights.eta);
  const float k = static_cast<float>(weights.xi * st.scale);
  for (size_t t = 0; t < advantages.size(); ++t) advantages[t] = eta * advantages[t] + k * u[t];
  return st;
}

}  // namespace mira::shaping
