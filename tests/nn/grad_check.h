// Finite-difference helpers for the nn tests: the slow, obviously-correct reference that every
// hand-written backward pass is checked against.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <span>
#include <vector>

#include "mira/core/rng.h"
#include "mira/nn/init.h"

namespace mira::nn::testing {

// dL/dtheta_i by central differences (L(theta + h e_i) - L(theta - h e_i)) / 2h for every i.
// `loss` reads theta through whatever it captured; theta is left as it was.
inline std::vector<double> NumericGradient(std::span<double> theta,
                                           const std::function<double()>& loss, double h = 1e-6) {
  std::vector<double> grad(theta.size());
  for (size_t i = 0; i < theta.size(); ++i) {
    const double saved = theta[i];
    theta[i] = saved + h;
    const double up = loss();
    theta[i] = saved - h;
    const double down = loss();
    theta[i] = saved;
    grad[i] = (up - down) / (2 * h);
  }
  return grad;
}

// The largest |a - n| / (|a| + |n| + floor) over the entries, with floor = floor_fraction times
// the largest |a|: a relative error per entry, except that entries far below the gradient's
// scale (saturated tanh units give ~1e-8) are judged against that scale, since their finite
// differences are dominated by rounding (~1e-10 absolute at h = 1e-6).
inline double MaxRelativeError(std::span<const double> analytic, std::span<const double> numeric,
                               double floor_fraction = 1e-3) {
  double scale = 0.0;
  for (double a : analytic) scale = std::max(scale, std::abs(a));
  const double floor = floor_fraction * scale + 1e-300;
  double worst = 0.0;
  for (size_t i = 0; i < analytic.size(); ++i) {
    const double err =
        std::abs(analytic[i] - numeric[i]) / (std::abs(analytic[i]) + std::abs(numeric[i]) + floor);
    worst = std::max(worst, err);
  }
  return worst;
}

// `count` values uniform in [lo, hi).
inline std::vector<double> Uniform(size_t count, double lo, double hi, core::Rng& rng) {
  std::vector<double> v(count);
  for (double& x : v) x = lo + (hi - lo) * rng.UniformDouble();
  return v;
}

// `count` values uniform in +-[lo, hi): bounded away from zero (clear of ReLU's kink).
inline std::vector<double> AwayFromZero(size_t count, double lo, double hi, core::Rng& rng) {
  std::vector<double> v = Uniform(count, lo, hi, rng);
  for (double& x : v) {
    if (rng.UniformDouble() < 0.5) x = -x;
  }
  return v;
}

// Sum_i a_i b_i: the scalar loss <dL/dy, y> whose gradient is the backward pass being checked.
inline double Dot(std::span<const double> a, std::span<const double> b) {
  double s = 0.0;
  for (size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

}  // namespace mira::nn::testing
