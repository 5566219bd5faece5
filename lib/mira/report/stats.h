// Statistics for reports over seeds: means and spreads, the interquartile mean with a
// stratified-bootstrap interval (Agarwal et al. 2021, "Deep RL at the edge of the statistical
// precipice"), Student's t distribution, Welch's unequal-variance t-test and the Mann-Whitney rank
// test (which also compares times to a threshold that some runs never reached).
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

namespace mira::report {

// What a statistic without data (no runs, no seed that reached a threshold) reports.
inline constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

double Mean(const std::vector<double>& x);
// Sample standard deviation (n - 1); 0 for fewer than two values.
double StdDev(const std::vector<double>& x);
// Mean of the values left after cutting floor(0.25 n) from each end of the sorted values (as
// scipy.stats.trim_mean(x, 0.25), which rliable's IQM uses); NaN for no values.
double InterquartileMean(std::vector<double> x);

struct Interval {
  double low = 0.0;
  double high = 0.0;
};
// Percentile interval (`level`, e.g. 0.95) of the IQM over `reps` stratified bootstrap
// resamples: each stratum (a task's runs) is resampled with replacement on its own, then the IQM
// of all resampled scores is taken. Seeded: the same inputs give the same interval.
Interval BootstrapIqmInterval(const std::vector<std::vector<double>>& strata, int reps,
                              double level, uint64_t seed);

// The regularised incomplete beta function I_x(a, b), for a, b > 0 and 0 <= x <= 1.
double IncompleteBeta(double a, double b, double x);
// Student's t distribution with `df` > 0 degrees of freedom: P(T <= t), and its inverse.
double StudentTCdf(double t, double df);
double StudentTQuantile(double p, double df);

// Welch's t-test of mean(a) - mean(b) (two-sided), with the Welch-Satterthwaite degrees of
// freedom and the 95% interval of the difference. Needs at least two values on each side
// (else every field but the difference is NaN).
struct WelchResult {
  double difference = 0.0;  // mean(a) - mean(b)
  double t = 0.0;
  double df = 0.0;
  double p = 0.0;
  Interval ci95;
};
WelchResult WelchTTest(const std::vector<double>& a, const std::vector<double>& b);

// The Mann-Whitney U test (two-sided) of `a` against `b`, ties given midranks. A value may be
// +infinity: a right-censored observation beyond every finite one (a run that never reached a
// threshold within the frames every run had), ranked after all finite values and tied with the
// other infinite ones; with censoring at one common point this is Gehan's generalised Wilcoxon
// test. The p-value is exact (the rank sum's distribution over every split of the pooled ranks
// into groups of the two sizes) for up to kExactRankTestMax values in all, else the normal
// approximation with the tie correction. NaN if either side is empty or holds a NaN.
inline constexpr int kExactRankTestMax = 100;
struct RankTestResult {
  double u = 0.0;  // pairs (x from a, y from b) with x > y, plus half the pairs with x == y
  double p = 0.0;
  bool exact = false;
};
RankTestResult MannWhitneyTest(const std::vector<double>& a, const std::vector<double>& b);

// The Wilson score interval of a success rate, `successes` of `n` > 0 trials, at normal quantile
// `z` (1.96: 95%), clamped to [0, 1] so that rounding never reports below 0 or above 1.
Interval WilsonInterval(double successes, double n, double z = 1.96);

}  // namespace mira::report
