// The annealed weights of the shaped advantage Ã_t = η_t·A_t + ξ_t·U_t (paper section 3.4):
// η ramps to 1, ξ anneals to 0, and ξ_t ≤ δ·η_t with δ < 1, 0 < η_t ≤ 1 (Assumption 2).
// A schedule maps training progress p ∈ [0, 1] (frames done / total frames) and, for the
// adaptive kind, the recent success rate to a value.
#pragma once

#include <string>
#include <vector>

namespace mira::shaping {

enum class ScheduleKind { kConstant, kLinear, kExponential, kCosine, kStep, kAdaptive };
// "constant", "linear", "exponential", "cosine", "step", "adaptive".
const char* ScheduleKindName(ScheduleKind kind);
const std::vector<std::string>& ScheduleKindNames();

struct Schedule {
  ScheduleKind kind = ScheduleKind::kConstant;
  double start = 0.0;              // value at p <= begin_at (constant: the value)
  double end = 0.0;                // value the schedule moves to
  double begin_at = 0.0;           // linear, cosine, exponential: where the change starts
  double end_at = 1.0;             // linear, cosine: where it reaches `end`
  double half_life = 0.1;          // exponential: progress over which the distance to `end` halves
  std::vector<double> values;      // step: value i holds from boundaries[i-1] to boundaries[i]
  std::vector<double> boundaries;  // step: ascending progress points, values.size() - 1 of them
  double success_target = 0.9;     // adaptive: success rate at which the value reaches `end`

  // The value at progress `p` (clamped to [0, 1]). `success_rate` is used by the adaptive kind
  // only (its start value while no episode has finished: pass NaN).
  double Value(double p, double success_rate) const;
  // The largest and smallest values the schedule can take (adaptive: between start and end).
  double Max() const;
  double Min() const;
  // The progress points where the value changes shape (for constraint checks).
  std::vector<double> Breakpoints() const;
};

// ξ and η together with δ.
struct ShapingWeights {
  double xi = 0.0;
  double eta = 1.0;
  double delta_t = 0.0;  // ξ_t / η_t: the ratio the paper plots
  bool clamped = false;  // ξ was lowered to δ·η
};

// ξ_t and η_t at `p`, with ξ_t ≤ δ·η_t enforced (the run-time guard; configs are checked by
// CheckSchedules when they load).
ShapingWeights WeightsAt(const Schedule& xi, const Schedule& eta, double delta, double p,
                         double success_rate);

// Checks 0 < η ≤ 1, 0 ≤ ξ and ξ ≤ δ·η over the whole run (every breakpoint of both schedules
// and a fine grid between; the adaptive kind at its extremes). Returns "" or a message naming
// the progress point and values where the constraint fails.
std::string CheckSchedules(const Schedule& xi, const Schedule& eta, double delta);

}  // namespace mira::shaping
