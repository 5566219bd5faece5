#include "mira/shaping/schedule.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace mira::shaping {

const char* ScheduleKindName(ScheduleKind kind) {
  switch (kind) {
    case ScheduleKind::kConstant: return "constant";
    case ScheduleKind::kLinear: return "linear";
    case ScheduleKind::kExponential: return "exponential";
    case ScheduleKind::kCosine: return "cosine";
    case ScheduleKind::kStep: return "step";
    case ScheduleKind::kAdaptive: return "adaptive";
  }
  return "constant";
}

const std::vector<std::string>& ScheduleKindNames() {
  static const std::vector<std::string> names = {"constant", "linear", "exponential",
                                                 "cosine",   "step",   "adaptive"};
  return names;
}

double Schedule::Value(double p, double success_rate) const {
  p = std::clamp(p, 0.0, 1.0);
  // Fraction of the way from begin_at to end_at.
  const auto fraction = [&] {
    if (p <= begin_at) return 0.0;
    if (p >= end_at || end_at <= begin_at) return 1.0;
    return (p - begin_at) / (end_at - begin_at);
  };
  switch (kind) {
    case ScheduleKind::kConstant: return start;
    case ScheduleKind::kLinear: return start + (end - start) * fraction();
    case ScheduleKind::kCosine:
      return start + (end - start) * 0.5 * (1.0 - std::cos(std::numbers::pi * fraction()));
    case ScheduleKind::kExponential:
      if (p <= begin_at) return start;
      return end + (start - end) * std::exp2(-(p - begin_at) / half_life);
    case ScheduleKind::kStep: {
      size_t i = 0;
      while (i < boundaries.size() && p >= boundaries[i]) ++i;
      return values.empty() ? start : values[std::min(i, values.size() - 1)];
    }
    case ScheduleKind::kAdaptive: {
      if (!std::isfinite(success_rate)) return start;
      const double f = std::clamp(success_rate / success_target, 0.0, 1.0);
      return start + (end - start) * f;
    }
  }
  return start;
}

double Schedule::Max() const {
  if (kind == ScheduleKind::kStep && !values.empty())
    return *std::max_element(values.begin(), values.end());
  if (kind == ScheduleKind::kConstant) return start;
  return std::max(start, end);
}

double Schedule::Min() const {
  if (kind == ScheduleKind::kStep && !values.empty())
    return *std::min_element(values.begin(), values.end());
  if (kind == ScheduleKind::kConstant) return start;
  return std::min(start, end);
}

std::vector<double> Schedule::Breakpoints() const {
  std::vector<double> points = {0.0, 1.0, begin_at, end_at};
  for (double b : boundaries) {
    points.push_back(b);
    points.push_back(std::nextafter(b, 0.0));
  }
  return points;
}

ShapingWeights WeightsAt(const Schedule& xi, const Schedule& eta, double delta, double p,
                         double success_rate) {
  ShapingWeights w;
  w.eta = std::clamp(eta.Value(p, success_rate), 1e-12, 1.0);
  w.xi = std::max(0.0, xi.Value(p, success_rate));
  if (w.xi > delta * w.eta) {
    w.xi = delta * w.eta;
    w.clamped = true;
  }
  w.delta_t = w.xi / w.eta;
  return w;
}

std::string CheckSchedules(const Schedule& xi, const Schedule& eta, double delta) {
  if (!(delta >= 0.0 && delta < 1.0)) return fmt::format("delta must be in [0, 1), got {}", delta);
  std::vector<double> points = xi.Breakpoints();
  const std::vector<double> more = eta.Breakpoints();
  points.insert(points.end(), more.begin(), more.end());
  for (int i = 0; i <= 1000; ++i) points.push_back(i / 1000.0);
  std::sort(points.begin(), points.end());
  const bool adaptive = xi.kind == ScheduleKind::kAdaptive || eta.kind == ScheduleKind::kAdaptive;
  for (double p : points) {
    if (p < 0.0 || p > 1.0) continue;
    // The adaptive kind can sit anywhere between its extremes: check both.
    const bool xa = xi.kind == ScheduleKind::kAdaptive, ea = eta.kind == ScheduleKind::kAdaptive;
    const double x = xa ? xi.Max() : xi.Value(p, NAN);
    const double x_low = xa ? xi.Min() : x;
    const double e = ea ? eta.Min() : eta.Value(p, NAN);
    const double e_high = ea ? eta.Max() : e;
    if (!(e > 0.0 && e_high <= 1.0)) {
      return fmt::format("eta must stay in (0, 1], it is {} at progress {:.3f}",
                         e > 0.0 ? e_high : e, p);
    }
    if (x_low < 0.0) {
      return fmt::format("xi must stay >= 0, it is {} at progress {:.3f}", x_low, p);
    }
    if (x > delta * e + 1e-12) {
      return fmt::format(
          "xi <= delta * eta fails at progress {:.3f}{}: xi = {}, eta = {}, delta = {} "
          "(delta * eta = {})",
          p, adaptive ? " (adaptive schedules checked at their extremes)" : "", x, e, delta,
          delta * e);
    }
  }
  return "";
}

}  // namespace mira::shaping
