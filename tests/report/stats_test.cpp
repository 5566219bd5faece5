#include "mira/report/stats.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "mira/core/rng.h"

using namespace mira::report;

TEST_CASE("Student's t quantiles match the printed tables", "[report][stats]") {
  // Two-sided 95% critical values (any statistics textbook's t table).
  CHECK(StudentTQuantile(0.975, 1) == Approx(12.7062).epsilon(1e-5));
  CHECK(StudentTQuantile(0.975, 2) == Approx(4.3027).epsilon(1e-4));
  CHECK(StudentTQuantile(0.975, 5) == Approx(2.5706).epsilon(1e-4));
  CHECK(StudentTQuantile(0.975, 10) == Approx(2.2281).epsilon(1e-4));
  CHECK(StudentTQuantile(0.975, 30) == Approx(2.0423).epsilon(1e-4));
  CHECK(StudentTQuantile(0.995, 10) == Approx(3.1693).epsilon(1e-4));
  CHECK(StudentTQuantile(0.975, 1e6) == Approx(1.95996).epsilon(1e-4));
  CHECK(StudentTQuantile(0.5, 7) == Approx(0.0).margin(1e-9));
  // The distribution is symmetric and the quantile inverts the CDF.
  for (double df : {0.5, 1.0, 2.5, 9.0, 100.0}) {
    for (double t : {-7.0, -1.3, 0.0, 0.4, 2.0, 15.0}) {
      CHECK(StudentTCdf(t, df) + StudentTCdf(-t, df) == Approx(1.0).margin(1e-12));
      const double p = StudentTCdf(t, df);
      if (p > 1e-9 && p < 1 - 1e-9) CHECK(StudentTQuantile(p, df) == Approx(t).margin(1e-7));
    }
  }
  // df = 1 is the Cauchy distribution: P(T <= t) = 1/2 + atan(t)/pi.
  for (double t : {-3.0, -0.5, 0.25, 1.0, 8.0}) {
    CHECK(StudentTCdf(t, 1.0) == Approx(0.5 + std::atan(t) / M_PI).margin(1e-12));
  }
  // df = 2 has a closed form too: 1/2 + t / (2 sqrt(2 + t^2)).
  for (double t : {-3.0, -0.5, 0.25, 1.0, 8.0}) {
    CHECK(StudentTCdf(t, 2.0) == Approx(0.5 + t / (2 * std::sqrt(2 + t * t))).margin(1e-12));
  }
}

TEST_CASE("the incomplete beta function against closed forms", "[report][stats]") {
  for (double x : {0.0, 0.1, 0.37, 0.5, 0.9, 1.0}) {
    CHECK(IncompleteBeta(1, 1, x) == Approx(x).margin(1e-14));                       // uniform
    CHECK(IncompleteBeta(2, 1, x) == Approx(x * x).margin(1e-14));                   // x^2
    CHECK(IncompleteBeta(1, 3, x) == Approx(1 - std::pow(1 - x, 3)).margin(1e-14));  // 1-(1-x)^3
    CHECK(IncompleteBeta(2.5, 4, x) + IncompleteBeta(4, 2.5, 1 - x) == Approx(1).margin(1e-12));
  }
  CHECK(std::isnan(IncompleteBeta(0, 1, 0.5)));
  CHECK(std::isnan(IncompleteBeta(1, 1, 1.5)));
}

TEST_CASE("Welch's t-test against worked examples", "[report][stats]") {
  // Wikipedia's "Welch's t-test", example 1: t = -2.46, df = 25.0, p = 0.021; p here from
  // Simpson integration of the t density (an independent computation): 0.0213780.
  const std::vector<double> a1 = {27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1,
                                  21.9, 22.6, 23.1, 19.6, 19.0, 21.7, 21.4};
  const std::vector<double> a2 = {27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0,
                                  24.8, 20.2, 21.9, 22.1, 22.9, 20.5, 24.4};
  const WelchResult w = WelchTTest(a1, a2);
  CHECK(w.t == Approx(-2.455356).epsilon(1e-5));
  CHECK(w.df == Approx(24.98853).epsilon(1e-5));
  CHECK(w.p == Approx(0.0213780).epsilon(1e-4));
  CHECK(w.ci95.high < 0.0);  // p < 0.05: the interval leaves out 0
  // a: mean 20, s^2 = 10; b: mean 14, s^2 = 12.5 (n 5 each), worked by hand: se = sqrt(4.5),
  // t = 6 / se = 2.828427, df = 4.5^2 / (2^2/4 + 2.5^2/4) = 7.902439; p by integration 0.0224798.
  const std::vector<double> a = {16, 18, 20, 22, 24};
  const std::vector<double> b = {14 - 2 * std::sqrt(5.0), 14 - std::sqrt(5.0), 14,
                                 14 + std::sqrt(5.0), 14 + 2 * std::sqrt(5.0)};
  const WelchResult r = WelchTTest(a, b);
  CHECK(r.difference == Approx(6.0));
  CHECK(r.t == Approx(2.828427).epsilon(1e-6));
  CHECK(r.df == Approx(7.902439).epsilon(1e-6));
  CHECK(r.p == Approx(0.0224798).epsilon(1e-4));
  const double q = StudentTQuantile(0.975, r.df);
  CHECK(r.ci95.low == Approx(6.0 - q * std::sqrt(4.5)));
  CHECK(r.ci95.high == Approx(6.0 + q * std::sqrt(4.5)));
  // The test is antisymmetric, and one value per side is not enough.
  const WelchResult s = WelchTTest(b, a);
  CHECK(s.t == Approx(-r.t));
  CHECK(s.p == Approx(r.p));
  CHECK(std::isnan(WelchTTest({1.0}, {1.0, 2.0}).p));
}

TEST_CASE("the interquartile mean trims a quarter from each end", "[report][stats]") {
  CHECK(InterquartileMean({1, 2, 3}) == Approx(2.0));                    // n 3: nothing cut
  CHECK(InterquartileMean({100, 1, 2, 3}) == Approx(2.5));               // n 4: one each end
  CHECK(InterquartileMean({9, 1, 5, 7, 3, 0, 100, 8}) == Approx(5.75));  // n 8: {3,5,7,8}
  CHECK(std::isnan(InterquartileMean({})));
  CHECK(Mean({1, 2, 3, 4}) == Approx(2.5));
  CHECK(StdDev({1, 2, 3, 4}) == Approx(std::sqrt(5.0 / 3.0)));
  CHECK(StdDev({7}) == 0.0);
}

TEST_CASE("the bootstrap interval covers the IQM and is reproducible", "[report][stats]") {
  mira::core::Rng rng(3);
  std::vector<std::vector<double>> strata(3);
  for (auto& s : strata) {
    for (int i = 0; i < 10; ++i) s.push_back(rng.UniformDouble());
  }
  std::vector<double> all;
  for (const auto& s : strata) all.insert(all.end(), s.begin(), s.end());
  const Interval ci = BootstrapIqmInterval(strata, 2000, 0.95, 7);
  const double iqm = InterquartileMean(all);
  CHECK(ci.low < iqm);
  CHECK(iqm < ci.high);
  CHECK(ci.high - ci.low < 0.5);
  const Interval again = BootstrapIqmInterval(strata, 2000, 0.95, 7);
  CHECK(again.low == ci.low);
  CHECK(again.high == ci.high);
  // Constant scores leave nothing to resample.
  const Interval flat = BootstrapIqmInterval({{0.5, 0.5, 0.5}}, 100, 0.95, 1);
  CHECK(flat.low == 0.5);
  CHECK(flat.high == 0.5);
  // A wider level gives a wider interval.
  const Interval wide = BootstrapIqmInterval(strata, 2000, 0.99, 7);
  CHECK(wide.low <= ci.low);
  CHECK(wide.high >= ci.high);
}

TEST_CASE("Wilson intervals match the published values and stay between 0 and 1",
          "[report][stats]") {
  // 5 of 10: the textbook example, [0.2366, 0.7634] at 95%.
  const Interval half = WilsonInterval(5, 10);
  CHECK(half.low == Approx(0.2366).margin(1e-4));
  CHECK(half.high == Approx(0.7634).margin(1e-4));
  // None and all of 10: one end exactly at the bound, the other at 1 - 0.7225.
  const Interval none = WilsonInterval(0, 10);
  CHECK(none.low == 0.0);
  CHECK(none.high == Approx(0.2775).margin(1e-4));
  const Interval all = WilsonInterval(10, 10);
  CHECK(all.low == Approx(0.7225).margin(1e-4));
  CHECK(all.high == 1.0);
  // 98 of 100, as `mira eval` prints it: [93.0%, 99.4%].
  const Interval eval = WilsonInterval(98, 100);
  CHECK(eval.low == Approx(0.9300).margin(1e-4));
  CHECK(eval.high == Approx(0.9945).margin(1e-4));
  // A wider z widens the interval around the same centre.
  const Interval wide = WilsonInterval(5, 10, 2.576);
  CHECK(wide.low < half.low);
  CHECK(wide.high > half.high);
  CHECK(wide.low + wide.high == Approx(1.0));
}

namespace {

// The two-sided rank-sum p-value by listing every split of the pooled values: the slow
// reference for MannWhitneyTest's counting.
double BruteForceRankP(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> pooled = a;
  pooled.insert(pooled.end(), b.begin(), b.end());
  const size_t n = pooled.size(), na = a.size();
  std::vector<double> rank(n);
  for (size_t i = 0; i < n; ++i) {
    double below = 0, equal = 0;
    for (double v : pooled) below += v < pooled[i], equal += v == pooled[i];
    rank[i] = below + (equal + 1) / 2;  // midrank
  }
  double observed = 0;
  for (size_t i = 0; i < na; ++i) observed += rank[i];
  const double mean = static_cast<double>(na) * static_cast<double>(n + 1) / 2;
  int extreme = 0, all = 0;
  for (uint32_t mask = 0; mask < (1u << n); ++mask) {
    if (static_cast<size_t>(__builtin_popcount(mask)) != na) continue;
    double sum = 0;
    for (size_t i = 0; i < n; ++i) sum += (mask >> i & 1u) ? rank[i] : 0.0;
    ++all;
    extreme += std::fabs(sum - mean) >= std::fabs(observed - mean) - 1e-9;
  }
  return static_cast<double>(extreme) / all;
}

}  // namespace

TEST_CASE("the Mann-Whitney test against worked examples and a full listing of splits",
          "[report][stats]") {
  // No overlap: 2 of the C(6 3) = 20 splits are as extreme (scipy's exact p 0.1); n 5 each:
  // 2 of 252.
  const RankTestResult small = MannWhitneyTest({1, 2, 3}, {4, 5, 6});
  CHECK(small.u == 0.0);
  CHECK(small.p == Approx(0.1));
  CHECK(small.exact);
  CHECK(MannWhitneyTest({6, 7, 8, 9, 10}, {1, 2, 3, 4, 5}).u == 25.0);
  CHECK(MannWhitneyTest({6, 7, 8, 9, 10}, {1, 2, 3, 4, 5}).p == Approx(2.0 / 252));
  // Ties and runs that never reached a threshold (infinity) against the listing.
  const std::vector<std::pair<std::vector<double>, std::vector<double>>> cases = {
      {{307, 520, 588, 640, 781}, {766, INFINITY, INFINITY, INFINITY, INFINITY}},
      {{1, 2, 2, 3, INFINITY}, {2, 3, 3, INFINITY, INFINITY, INFINITY}},
      {{5, 5, 5}, {5, 5, 5, 5}},
      {{0.1, 0.4, 0.4, 0.9, 0.2, 0.7}, {0.3, 0.4, 0.8, 0.8, 0.05, 0.6, 0.9}},
      {{INFINITY, INFINITY}, {1, 2, 3, 4, 5, 6, 7, 8}}};
  for (const auto& [a, b] : cases) {
    CAPTURE(a, b);
    const RankTestResult t = MannWhitneyTest(a, b);
    CHECK(t.exact);
    CHECK(t.p == Approx(BruteForceRankP(a, b)).margin(1e-12));
    // U counts the pairs a wins, ties as half.
    double u = 0;
    for (double x : a) {
      for (double y : b) u += x > y ? 1.0 : x == y ? 0.5 : 0.0;
    }
    CHECK(t.u == u);
    CHECK(MannWhitneyTest(b, a).p == Approx(t.p).margin(1e-12));  // symmetric
  }
  // Above kExactRankTestMax values, the normal approximation: 51 evens against 51 odds, worked
  // by hand: U = 0 + 1 + ... + 50 = 1275, mean 1300.5, variance 51 * 51 * 103 / 12, p 0.86449.
  std::vector<double> evens, odds;
  for (int i = 0; i <= 50; ++i) evens.push_back(2 * i), odds.push_back(2 * i + 1);
  const RankTestResult big = MannWhitneyTest(evens, odds);
  CHECK_FALSE(big.exact);
  CHECK(big.u == 1275.0);
  CHECK(big.p == Approx(0.86449).epsilon(1e-4));
  // The exact count agrees with the approximation where both apply (50 against 50).
  evens.pop_back(), odds.pop_back();
  const RankTestResult edge = MannWhitneyTest(evens, odds);
  CHECK(edge.exact);
  CHECK(edge.p == Approx(0.86).margin(0.02));
  CHECK(std::isnan(MannWhitneyTest({}, {1.0}).p));
  CHECK(std::isnan(MannWhitneyTest({NAN}, {1.0}).p));
}
