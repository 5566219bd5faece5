// The shaped advantage Ã = η·A + ξ·Ū·U with Ū = max(mean |A|, floor), values worked by hand.
#include "mira/shaping/advantage.h"

#include <catch2/catch.hpp>
#include <vector>

namespace mira::shaping {
namespace {

ShapingWeights Weights(double xi, double eta) {
  ShapingWeights w;
  w.xi = xi;
  w.eta = eta;
  return w;
}

TEST_CASE("the shaped advantage scales U by the batch's mean |A| above the floor",
          "[shaping][advantage]") {
  // A = (2, -4, 1, -1): mean |A| = 8 / 4 = 2 > floor 0.05, so Ū = 2 (a scale other than 1,
  // so that leaving it out changes the result).
  std::vector<float> a = {2.0f, -4.0f, 1.0f, -1.0f};
  const std::vector<float> u = {0.0f, 0.5f, 1.0f, 0.0f};
  const ShapingStats st = ShapeAdvantages(a, u, Weights(0.2, 0.75), 0.05);
  CHECK(st.adv_abs_mean == Approx(2.0));
  CHECK(st.scale == Approx(2.0));
  CHECK(st.u_mean == Approx(1.5 / 4));
  CHECK(st.u_nonzero_frac == Approx(0.5));
  // Ã = 0.75 A + 0.2 * 2 * U.
  CHECK(a[0] == Approx(1.5));
  CHECK(a[1] == Approx(-3.0 + 0.2));
  CHECK(a[2] == Approx(0.75 + 0.4));
  CHECK(a[3] == Approx(-0.75));
}

TEST_CASE("the shaped advantage uses the floor when A all but vanishes", "[shaping][advantage]") {
  // mean |A| = 0.004 < floor 0.05: Ū = 0.05, so U still acts (Theorem 1's regime).
  std::vector<float> a = {0.004f, -0.004f, 0.004f, -0.004f};
  const std::vector<float> u = {1.0f, 0.0f, 0.0f, 0.25f};
  const ShapingStats st = ShapeAdvantages(a, u, Weights(0.5, 1.0), 0.05);
  CHECK(st.adv_abs_mean == Approx(0.004));
  CHECK(st.scale == Approx(0.05));
  // Ã = A + 0.5 * 0.05 * U.
  CHECK(a[0] == Approx(0.004 + 0.025));
  CHECK(a[1] == Approx(-0.004));
  CHECK(a[2] == Approx(0.004));
  CHECK(a[3] == Approx(-0.004 + 0.00625));
}

TEST_CASE("with xi 0 and eta 1 the advantages are left as they were", "[shaping][advantage]") {
  std::vector<float> a = {0.3f, -1.7f, 2.25f};
  const std::vector<float> before = a;
  const std::vector<float> u = {1.0f, 1.0f, 0.5f};
  ShapeAdvantages(a, u, Weights(0.0, 1.0), 0.05);
  CHECK(a == before);
}

}  // namespace
}  // namespace mira::shaping
