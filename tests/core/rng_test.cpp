// Seeded streams: reproducible, independent by name and index, and uniform.
#include "mira/core/rng.h"

#include <catch2/catch.hpp>
#include <vector>

using mira::core::DeriveSeed;
using mira::core::Rng;

TEST_CASE("the same seed gives the same stream and its state round-trips", "[rng]") {
  Rng a(42), b(42);
  for (int i = 0; i < 100; ++i) CHECK(a.NextU64() == b.NextU64());
  Rng c(0);
  c.SetState(a.GetState());
  CHECK(c.NextU64() == a.NextU64());
}

TEST_CASE("derived seeds differ by name and by index", "[rng]") {
  CHECK(DeriveSeed(1, "policy") != DeriveSeed(1, "levels"));
  CHECK(DeriveSeed(1, "levels", 0) != DeriveSeed(1, "levels", 1));
  CHECK(DeriveSeed(1, "levels", 0) != DeriveSeed(2, "levels", 0));
  CHECK(DeriveSeed(7, "x", 3) == DeriveSeed(7, "x", 3));
}

TEST_CASE("UniformInt covers its range evenly", "[rng]") {
  Rng rng(3);
  std::vector<int> counts(7, 0);
  const int n = 70000;
  for (int i = 0; i < n; ++i) {
    const auto v = rng.UniformInt(-2, 5);
    REQUIRE(v >= -2);
    REQUIRE(v < 5);
    ++counts[v + 2];
  }
  // Each bin expects 10000; 5 sigma is about 450.
  for (int c : counts) CHECK(std::abs(c - n / 7) < 450);
}

TEST_CASE("UniformDouble lies in the unit interval with mean one half", "[rng]") {
  Rng rng(9);
  double sum = 0;
  for (int i = 0; i < 100000; ++i) {
    const double u = rng.UniformDouble();
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    sum += u;
  }
  CHECK(sum / 100000 == Approx(0.5).margin(0.005));
}
