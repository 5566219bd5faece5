// The ξ and η schedules: every kind's values, the run-time clamp ξ <= δη and the load-time check.
#include "mira/shaping/schedule.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

namespace mira::shaping {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Schedule Constant(double v) {
  Schedule s;
  s.kind = ScheduleKind::kConstant;
  s.start = v;
  return s;
}

Schedule Linear(double start, double end, double begin_at = 0.0, double end_at = 1.0) {
  Schedule s;
  s.kind = ScheduleKind::kLinear;
  s.start = start;
  s.end = end;
  s.begin_at = begin_at;
  s.end_at = end_at;
  return s;
}

Schedule Step(std::vector<double> values, std::vector<double> boundaries) {
  Schedule s;
  s.kind = ScheduleKind::kStep;
  s.values = std::move(values);
  s.boundaries = std::move(boundaries);
  return s;
}

Schedule Adaptive(double start, double end, double target = 0.9) {
  Schedule s;
  s.kind = ScheduleKind::kAdaptive;
  s.start = start;
  s.end = end;
  s.success_target = target;
  return s;
}

TEST_CASE("schedule kinds have their names", "[shaping][schedule]") {
  CHECK(std::string(ScheduleKindName(ScheduleKind::kConstant)) == "constant");
  CHECK(std::string(ScheduleKindName(ScheduleKind::kLinear)) == "linear");
  CHECK(std::string(ScheduleKindName(ScheduleKind::kExponential)) == "exponential");
  CHECK(std::string(ScheduleKindName(ScheduleKind::kCosine)) == "cosine");
  CHECK(std::string(ScheduleKindName(ScheduleKind::kStep)) == "step");
  CHECK(std::string(ScheduleKindName(ScheduleKind::kAdaptive)) == "adaptive");
  CHECK(ScheduleKindNames() == std::vector<std::string>{"constant", "linear", "exponential",
                                                        "cosine", "step", "adaptive"});
}

TEST_CASE("a constant schedule is its start everywhere", "[shaping][schedule]") {
  const Schedule s = Constant(0.3);
  for (double p : {-1.0, 0.0, 0.5, 1.0, 2.0}) CHECK(s.Value(p, 0.5) == 0.3);
  CHECK(s.Value(0.5, kNaN) == 0.3);
  CHECK(s.Max() == 0.3);
  CHECK(s.Min() == 0.3);
}

TEST_CASE("a linear schedule moves from start to end between begin_at and end_at",
          "[shaping][schedule]") {
  const Schedule eta = Linear(0.5, 1.0, 0.0, 0.4);  // the suggested η
  CHECK(eta.Value(0.0, kNaN) == 0.5);
  CHECK(eta.Value(0.1, kNaN) == Approx(0.625));
  CHECK(eta.Value(0.2, kNaN) == Approx(0.75));
  CHECK(eta.Value(0.4, kNaN) == Approx(1.0));
  CHECK(eta.Value(0.8, kNaN) == 1.0);
  CHECK(eta.Value(-0.5, kNaN) == 0.5);  // progress is clamped to [0, 1]
  CHECK(eta.Value(3.0, kNaN) == 1.0);
  const Schedule xi = Linear(0.3, 0.0, 0.2, 0.6);
  CHECK(xi.Value(0.1, kNaN) == 0.3);
  CHECK(xi.Value(0.2, kNaN) == 0.3);
  CHECK(xi.Value(0.4, kNaN) == Approx(0.15));
  CHECK(xi.Value(0.5, kNaN) == Approx(0.075));
  CHECK(xi.Value(0.6, kNaN) == Approx(0.0).margin(1e-15));
  CHECK(xi.Value(1.0, kNaN) == 0.0);
  CHECK(xi.Max() == 0.3);
  CHECK(xi.Min() == 0.0);
  // A degenerate window jumps at begin_at.
  const Schedule jump = Linear(1.0, 0.0, 0.5, 0.5);
  CHECK(jump.Value(0.5, kNaN) == 1.0);
  CHECK(jump.Value(0.50001, kNaN) == 0.0);
}

TEST_CASE("a cosine schedule follows half a cosine between its points", "[shaping][schedule]") {
  Schedule s = Linear(0.2, 0.0, 0.0, 0.5);
  s.kind = ScheduleKind::kCosine;
  CHECK(s.Value(0.0, kNaN) == 0.2);
  CHECK(s.Value(0.25, kNaN) == Approx(0.1));  // half-way in time, half-way in value
  CHECK(s.Value(0.125, kNaN) == Approx(0.2 - 0.2 * 0.5 * (1.0 - std::cos(std::numbers::pi / 4))));
  CHECK(s.Value(0.5, kNaN) == Approx(0.0).margin(1e-15));
  CHECK(s.Value(0.9, kNaN) == Approx(0.0).margin(1e-15));
  // Slow at both ends: less change in the first tenth than a line.
  CHECK(s.Value(0.05, kNaN) > 0.2 - 0.2 * 0.1);
}

TEST_CASE("an exponential schedule halves its distance to the end every half life",
          "[shaping][schedule]") {
  Schedule s;
  s.kind = ScheduleKind::kExponential;
  s.start = 0.8;
  s.end = 0.0;
  s.half_life = 0.1;
  CHECK(s.Value(0.0, kNaN) == 0.8);
  CHECK(s.Value(0.1, kNaN) == Approx(0.4));
  CHECK(s.Value(0.2, kNaN) == Approx(0.2));
  CHECK(s.Value(0.35, kNaN) == Approx(0.8 * std::pow(0.5, 3.5)));
  s.begin_at = 0.3;
  s.end = 0.1;
  CHECK(s.Value(0.2, kNaN) == 0.8);
  CHECK(s.Value(0.3, kNaN) == 0.8);
  CHECK(s.Value(0.4, kNaN) == Approx(0.1 + 0.7 * 0.5));
  CHECK(s.Value(1.0, kNaN) == Approx(0.1 + 0.7 * std::pow(0.5, 7.0)));
  CHECK(s.Max() == 0.8);
  CHECK(s.Min() == 0.1);
  // Rising towards 1 (an η).
  Schedule up = s;
  up.start = 0.5;
  up.end = 1.0;
  up.begin_at = 0.0;
  CHECK(up.Value(0.1, kNaN) == Approx(0.75));
}

TEST_CASE("a step schedule holds each value from its boundary to the next", "[shaping][schedule]") {
  const Schedule s = Step({0.25, 0.15}, {0.5});  // DoorKey's two values
  CHECK(s.Value(0.0, kNaN) == 0.25);
  CHECK(s.Value(0.49, kNaN) == 0.25);
  CHECK(s.Value(std::nextafter(0.5, 0.0), kNaN) == 0.25);
  CHECK(s.Value(0.5, kNaN) == 0.15);  // a boundary starts the next value
  CHECK(s.Value(1.0, kNaN) == 0.15);
  CHECK(s.Max() == 0.25);
  CHECK(s.Min() == 0.15);
  const Schedule three = Step({0.3, 0.2, 0.1}, {0.25, 0.75});
  CHECK(three.Value(0.1, kNaN) == 0.3);
  CHECK(three.Value(0.25, kNaN) == 0.2);
  CHECK(three.Value(0.5, kNaN) == 0.2);
  CHECK(three.Value(0.75, kNaN) == 0.1);
  CHECK(three.Value(2.0, kNaN) == 0.1);
  CHECK(three.Min() == 0.1);
  CHECK(three.Max() == 0.3);
  // The breakpoints include each boundary and the point just before it.
  const std::vector<double> points = three.Breakpoints();
  for (double b : {0.0, 1.0, 0.25, 0.75, std::nextafter(0.25, 0.0), std::nextafter(0.75, 0.0)}) {
    CHECK(std::find(points.begin(), points.end(), b) != points.end());
  }
}

TEST_CASE("an adaptive schedule follows the success rate, its start while none is known",
          "[shaping][schedule]") {
  const Schedule s = Adaptive(0.3, 0.0, 0.9);
  CHECK(s.Value(0.5, kNaN) == 0.3);
  CHECK(s.Value(0.5, std::numeric_limits<double>::infinity()) == 0.3);
  CHECK(s.Value(0.5, 0.0) == 0.3);
  CHECK(s.Value(0.5, 0.45) == Approx(0.15));
  CHECK(s.Value(0.5, 0.9) == Approx(0.0).margin(1e-15));
  CHECK(s.Value(0.5, 1.0) == Approx(0.0).margin(1e-15));  // past the target: the end
  CHECK(s.Value(0.5, -0.2) == 0.3);
  // Progress does not matter.
  CHECK(s.Value(0.0, 0.45) == s.Value(1.0, 0.45));
  CHECK(s.Max() == 0.3);
  CHECK(s.Min() == 0.0);
  const Schedule eta = Adaptive(0.5, 1.0, 0.5);
  CHECK(eta.Value(0.2, 0.25) == Approx(0.75));
  CHECK(eta.Value(0.2, kNaN) == 0.5);
}

TEST_CASE("WeightsAt clamps xi to delta times eta", "[shaping][schedule]") {
  ShapingWeights w = WeightsAt(Constant(0.5), Constant(0.5), 0.9, 0.3, kNaN);
  CHECK(w.eta == 0.5);
  CHECK(w.xi == Approx(0.45));
  CHECK(w.clamped);
  CHECK(w.delta_t == Approx(0.9));

  w = WeightsAt(Constant(0.2), Constant(0.5), 0.9, 0.3, kNaN);
  CHECK(w.xi == 0.2);
  CHECK_FALSE(w.clamped);
  CHECK(w.delta_t == Approx(0.4));

  // Exactly at the bound: not clamped.
  w = WeightsAt(Constant(0.45), Constant(0.5), 0.9, 0.3, kNaN);
  CHECK(w.xi == 0.45);
  CHECK_FALSE(w.clamped);

  // Along the suggested schedules.
  const Schedule xi = Linear(0.9, 0.0, 0.0, 0.4);
  const Schedule eta = Linear(0.5, 1.0, 0.0, 0.4);
  w = WeightsAt(xi, eta, 0.9, 0.0, kNaN);
  CHECK(w.xi == Approx(0.45));  // 0.9 > 0.9 * 0.5
  CHECK(w.clamped);
  w = WeightsAt(xi, eta, 0.9, 0.2, kNaN);
  CHECK(w.eta == Approx(0.75));
  CHECK(w.xi == Approx(0.45));  // 0.45 <= 0.675
  CHECK_FALSE(w.clamped);
  w = WeightsAt(xi, eta, 0.9, 1.0, kNaN);
  CHECK(w.eta == 1.0);
  CHECK(w.xi == 0.0);
  CHECK(w.delta_t == 0.0);

  // Out-of-range values are brought back: η to (0, 1], ξ to >= 0.
  w = WeightsAt(Constant(-0.1), Constant(1.5), 0.5, 0.5, kNaN);
  CHECK(w.eta == 1.0);
  CHECK(w.xi == 0.0);
  w = WeightsAt(Constant(0.1), Constant(0.0), 0.5, 0.5, kNaN);
  CHECK(w.eta > 0.0);
  CHECK(w.xi <= 0.5 * w.eta);
  CHECK(w.clamped);
  // The adaptive kind reads the success rate.
  w = WeightsAt(Adaptive(0.4, 0.0, 0.8), Constant(1.0), 0.9, 0.5, 0.4);
  CHECK(w.xi == Approx(0.2));
}

TEST_CASE("WeightsAt keeps xi within delta eta over a whole run", "[shaping][schedule]") {
  const Schedule xi = Step({0.6, 0.3, 0.1}, {0.3, 0.6});
  const Schedule eta = Linear(0.2, 1.0, 0.0, 0.5);
  for (int i = 0; i <= 100; ++i) {
    const double p = i / 100.0;
    const ShapingWeights w = WeightsAt(xi, eta, 0.8, p, kNaN);
    INFO("p " << p);
    CHECK(w.xi <= 0.8 * w.eta + 1e-15);
    CHECK(w.eta > 0.0);
    CHECK(w.eta <= 1.0);
    CHECK(w.clamped == (xi.Value(p, kNaN) > 0.8 * eta.Value(p, kNaN)));
  }
}

TEST_CASE("CheckSchedules accepts schedules that keep the constraints", "[shaping][schedule]") {
  CHECK(CheckSchedules(Linear(0.25, 0.0, 0.0, 0.4), Linear(0.5, 1.0, 0.0, 0.4), 0.9) == "");
  CHECK(CheckSchedules(Step({0.25, 0.15}, {0.5}), Linear(0.5, 1.0, 0.0, 0.4), 0.9) == "");
  CHECK(CheckSchedules(Constant(0.0), Constant(1.0), 0.0) == "");
  CHECK(CheckSchedules(Constant(0.45), Constant(0.5), 0.9) == "");  // exactly at the bound
  CHECK(CheckSchedules(Adaptive(0.4, 0.0), Constant(0.5), 0.9) == "");
  CHECK(CheckSchedules(Constant(0.2), Adaptive(0.5, 1.0), 0.5) == "");
  Schedule cosine = Linear(0.3, 0.0, 0.0, 0.5);
  cosine.kind = ScheduleKind::kCosine;
  Schedule exponential;
  exponential.kind = ScheduleKind::kExponential;
  exponential.start = 0.5;
  exponential.end = 1.0;
  exponential.half_life = 0.05;
  CHECK(CheckSchedules(cosine, Linear(0.5, 1.0, 0.0, 0.4), 0.9) == "");
  CHECK(CheckSchedules(Constant(0.1), exponential, 0.5) == "");
}

TEST_CASE("CheckSchedules refuses eta outside 0 to 1", "[shaping][schedule]") {
  std::string error = CheckSchedules(Constant(0.0), Constant(0.0), 0.9);
  CHECK_THAT(error, Catch::Contains("eta"));
  error = CheckSchedules(Constant(0.0), Constant(1.2), 0.9);
  CHECK_THAT(error, Catch::Contains("eta"));
  error = CheckSchedules(Constant(0.0), Linear(0.5, 1.1, 0.0, 1.0), 0.9);
  CHECK_THAT(error, Catch::Contains("eta"));
  error = CheckSchedules(Constant(0.0), Linear(0.0, 1.0, 0.1, 0.5), 0.9);  // 0 until 0.1
  CHECK_THAT(error, Catch::Contains("eta"));
  error = CheckSchedules(Constant(0.0), Step({1.0, 0.0}, {0.9}), 0.9);
  CHECK_THAT(error, Catch::Contains("eta") && Catch::Contains("0.900"));
}

TEST_CASE("CheckSchedules refuses an adaptive eta that can leave 0 to 1", "[shaping][schedule]") {
  // Adaptive schedules are checked at their extremes: this η reaches 1.2 at high success.
  CHECK_THAT(CheckSchedules(Constant(0.0), Adaptive(0.5, 1.2), 0.9), Catch::Contains("eta"));
  // And this one starts at 0.
  CHECK_THAT(CheckSchedules(Constant(0.0), Adaptive(0.0, 1.0), 0.9), Catch::Contains("eta"));
}

TEST_CASE("CheckSchedules refuses a negative xi", "[shaping][schedule]") {
  CHECK_THAT(CheckSchedules(Constant(-0.1), Constant(1.0), 0.9), Catch::Contains("xi"));
  CHECK_THAT(CheckSchedules(Linear(0.2, -0.1), Constant(1.0), 0.9), Catch::Contains("xi"));
  CHECK_THAT(CheckSchedules(Adaptive(0.2, -0.1), Constant(1.0), 0.9), Catch::Contains("xi"));
}

TEST_CASE("CheckSchedules refuses xi above delta eta at any point", "[shaping][schedule]") {
  // Everywhere.
  std::string error = CheckSchedules(Constant(0.5), Constant(0.5), 0.9);
  CHECK_THAT(error, Catch::Contains("xi <= delta * eta") && Catch::Contains("0.000"));
  // Only early, while η is still low.
  error = CheckSchedules(Constant(0.3), Linear(0.2, 1.0, 0.0, 0.5), 0.9);
  CHECK_THAT(error, Catch::Contains("xi <= delta * eta"));
  // Only late: ξ steps up where η does not follow.
  error = CheckSchedules(Step({0.1, 0.5}, {0.8}), Constant(0.5), 0.9);
  CHECK_THAT(error, Catch::Contains("xi <= delta * eta") && Catch::Contains("0.800"));
  // Only within a window narrower than the check's grid: found through the breakpoints.
  error = CheckSchedules(Step({0.1, 0.5, 0.1}, {0.3004, 0.3006}), Constant(0.5), 0.9);
  CHECK_THAT(error, Catch::Contains("xi <= delta * eta"));
  // An adaptive ξ at its largest.
  error = CheckSchedules(Adaptive(0.5, 0.0), Constant(0.5), 0.9);
  CHECK_THAT(error, Catch::Contains("xi <= delta * eta") && Catch::Contains("adaptive"));
  // An adaptive η at its smallest.
  error = CheckSchedules(Constant(0.3), Adaptive(0.3, 1.0), 0.9);
  CHECK_THAT(error, Catch::Contains("xi <= delta * eta") && Catch::Contains("adaptive"));
}

TEST_CASE("CheckSchedules refuses delta outside 0 to 1", "[shaping][schedule]") {
  for (double delta : {1.0, 1.5, -0.1, kNaN}) {
    INFO("delta " << delta);
    CHECK_THAT(CheckSchedules(Constant(0.0), Constant(1.0), delta), Catch::Contains("delta"));
  }
  CHECK(CheckSchedules(Constant(0.0), Constant(1.0), std::nextafter(1.0, 0.0)) == "");
}

}  // namespace
}  // namespace mira::shaping
