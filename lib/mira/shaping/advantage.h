// The shaped advantage of the paper's Algorithm "Shaped PPO actor":
//   Ã_t = η_t·A_t + ξ_t·Ū·U_t,   Ū = max(mean_t |A_t|, floor)
// (Assumption 1b scales U to the batch's advantages; the floor keeps U acting when A is nearly
// zero everywhere, the very case Theorem 1 is about).
#pragma once

#include <span>

#include "mira/shaping/schedule.h"

namespace mira::shaping {

// What one shaping step saw.
struct ShapingStats {
  double adv_abs_mean = 0.0;    // mean |A| before shaping
  double scale = 0.0;           // Ū = max(adv_abs_mean, floor)
  double u_mean = 0.0;          // mean U
  double u_nonzero_frac = 0.0;  // share of steps with U > 0
};

// Replaces `advantages` by Ã in place (`u` of the same length, U_t in [0, 1]).
ShapingStats ShapeAdvantages(std::span<float> advantages, std::span<const float> u,
                             const ShapingWeights& weights, double adv_floor);

}  // namespace mira::shaping
