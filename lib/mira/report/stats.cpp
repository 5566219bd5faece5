#include "mira/report/stats.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <utility>

#include "mira/core/rng.h"

namespace mira::report {

namespace {

// The continued fraction of I_x(a, b) (modified Lentz), valid for x < (a + 1) / (a + b + 2).
double BetaFraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300;
  constexpr double kEps = 1e-15;
  double c = 1.0;
  double d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::fabs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= 10000; ++m) {
    const double m2 = 2.0 * m;
    double num = m * (b - m) * x / ((a + m2 - 1.0) * (a + m2));
    d = 1.0 + num * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + num / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    h *= d * c;
    num = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0));
    d = 1.0 + num * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + num / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double step = d * c;
    h *= step;
    if (std::fabs(step - 1.0) < kEps) break;
  }
  return h;
}
}  // namespace

double Mean(const std::vector<double>& x) {
  if (x.empty()) return kNan;
  double s = 0.0;
  for (double v : x) s += v;
  return s / static_cast<double>(x.size());
}

double StdDev(const std::vector<double>& x) {
  if (x.size() < 2) return 0.0;
  const double m = Mean(x);
  double s = 0.0;
  for (double v : x) s += (v - m) * (v - m);
  return std::sqrt(s / static_cast<double>(x.size() - 1));
}

double InterquartileMean(std::vector<double> x) {
  if (x.empty()) return kNan;
  std::sort(x.begin(), x.end());
  const size_t cut = x.size() / 4;  // floor(0.25 n)
  double s = 0.0;
  for (size_t i = cut; i < x.size() - cut; ++i) s += x[i];
  return s / static_cast<double>(x.size() - 2 * cut);
}

Interval BootstrapIqmInterval(const std::vector<std::vector<double>>& strata, int reps,
                              double level, uint64_t seed) {
  size_t total = 0;
  for (const auto& s : strata) total += s.size();
  if (total == 0 || reps <= 0) return {kNan, kNan};
  core::Rng rng(core::DeriveSeed(seed, "report.bootstrap"));
  std::vector<double> iqms(static_cast<size_t>(reps));
  std::vector<double> sample;
  sample.reserve(total);
  for (int r = 0; r < reps; ++r) {
    sample.clear();
    for (const auto& s : strata) {
      for (size_t k = 0; k < s.size(); ++k) {
        sample.push_back(s[static_cast<size_t>(rng.UniformInt(0, static_cast<int64_t>(s.size())))]);
      }
    }
    iqms[static_cast<size_t>(r)] = InterquartileMean(sample);
  }
  std::sort(iqms.begin(), iqms.end());
  // Percentiles with linear interpolation between order statistics (numpy's default).
  const auto percentile = [&](double q) {
    const double pos = q * static_cast<double>(iqms.size() - 1);
    const size_t lo = static_cast<size_t>(std::floor(pos));
    const size_t hi = std::min(lo + 1, iqms.size() - 1);
    return iqms[lo] + (pos - static_cast<double>(lo)) * (iqms[hi] - iqms[lo]);
  };
  const double tail = (1.0 - level) / 2.0;
  return {percentile(tail), percentile(1.0 - tail)};
}

double IncompleteBeta(double a, double b, double x) {
  if (!(a > 0.0) || !(b > 0.0) || !(x >= 0.0) || !(x <= 1.0)) return kNan;
  if (x == 0.0 || x == 1.0) return x;
  const double log_front =
      std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  const double front = std::exp(log_front);
  if (x < (a + 1.0) / (a + b + 2.0)) return front * BetaFraction(a, b, x) / a;
  return 1.0 - front * BetaFraction(b, a, 1.0 - x) / b;
}

double StudentTCdf(double t, double df) {
  if (!(df > 0.0) || std::isnan(t)) return kNan;
  if (std::isinf(t)) return t > 0 ? 1.0 : 0.0;
  // P(|T| > |t|) = I_{df/(df+t^2)}(df/2, 1/2) = 1 - I_{t^2/(df+t^2)}(1/2, df/2); the second
  // form keeps its precision for small t, where df/(df+t^2) rounds to 1.
  const double t2 = t * t;
  const double outside = t2 < df ? 1.0 - IncompleteBeta(0.5, df / 2.0, t2 / (df + t2))
                                 : IncompleteBeta(df / 2.0, 0.5, df / (df + t2));
  const double tail = 0.5 * outside;
  return t > 0 ? 1.0 - tail : tail;
}

double StudentTQuantile(double p, double df) {
  if (!(p > 0.0) || !(p < 1.0) || !(df > 0.0)) return kNan;
  double lo = -1.0, hi = 1.0;
  while (StudentTCdf(lo, df) > p) lo *= 2.0;
  while (StudentTCdf(hi, df) < p) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * std::max(1.0, std::fabs(hi)); ++i) {
    const double mid = 0.5 * (lo + hi);
    (StudentTCdf(mid, df) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

WelchResult WelchTTest(const std::vector<double>& a, const std::vector<double>& b) {
  WelchResult r;
  r.difference = Mean(a) - Mean(b);
  if (a.size() < 2 || b.size() < 2) {
    r.t = r.df = r.p = r.ci95.low = r.ci95.high = kNan;
    return r;
  }
  const double va = StdDev(a) * StdDev(a) / static_cast<double>(a.size());
  const double vb = StdDev(b) * StdDev(b) / static_cast<double>(b.size());
  const double se = std::sqrt(va + vb);
  if (se == 0.0) {
    // Both samples constant: no spread to test against.
    r.t = r.difference == 0.0 ? 0.0 : std::copysign(INFINITY, r.difference);
    r.df = static_cast<double>(a.size() + b.size() - 2);
    r.p = r.difference == 0.0 ? 1.0 : 0.0;
    r.ci95 = {r.difference, r.difference};
    return r;
  }
  r.t = r.difference / se;
  r.df =
      (va + vb) * (va + vb) /
      (va * va / static_cast<double>(a.size() - 1) + vb * vb / static_cast<double>(b.size() - 1));
  r.p = 2.0 * (1.0 - StudentTCdf(std::fabs(r.t), r.df));
  const double q = StudentTQuantile(0.975, r.df);
  r.ci95 = {r.difference - q * se, r.difference + q * se};
  return r;
}

RankTestResult MannWhitneyTest(const std::vector<double>& a, const std::vector<double>& b) {
  RankTestResult r;
  const auto has_nan = [](const std::vector<double>& x) {
    return std::any_of(x.begin(), x.end(), [](double v) { return std::isnan(v); });
  };
  if (a.empty() || b.empty() || has_nan(a) || has_nan(b)) {
    r.u = r.p = kNan;
    return r;
  }
  const size_t na = a.size(), n = a.size() + b.size();
  std::vector<std::pair<double, bool>> pooled;  // value, from a
  pooled.reserve(n);
  for (double v : a) pooled.emplace_back(v, true);
  for (double v : b) pooled.emplace_back(v, false);
  std::sort(pooled.begin(), pooled.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  // Twice the midranks, so that they are integers: a run of ties over positions i..j-1
  // (ranks i+1..j) has midrank (i + 1 + j) / 2.
  std::vector<int64_t> rank2(n);
  int64_t rank2_sum_a = 0;
  double tie_term = 0.0;  // sum of t^3 - t over the runs of ties
  for (size_t i = 0; i < n;) {
    size_t j = i + 1;
    while (j < n && pooled[j].first == pooled[i].first) ++j;
    for (size_t k = i; k < j; ++k) {
      rank2[k] = static_cast<int64_t>(i + 1 + j);
      if (pooled[k].second) rank2_sum_a += rank2[k];
    }
    const double t = static_cast<double>(j - i);
    tie_term += t * t * t - t;
    i = j;
  }
  const double nad = static_cast<double>(na), nbd = static_cast<double>(b.size());
  r.u = static_cast<double>(rank2_sum_a) / 2.0 - nad * (nad + 1.0) / 2.0;
  // Under the null every split is equally likely; E[2 R_a] = na (n + 1).
  const int64_t mean2 = static_cast<int64_t>(na * (n + 1));
  const int64_t observed = std::llabs(rank2_sum_a - mean2);
  if (n <= static_cast<size_t>(kExactRankTestMax)) {
    // ways[k][s]: subsets of k pooled values whose doubled ranks sum to s.
    const int64_t max_sum = static_cast<int64_t>(n * (n + 1));
    std::vector<std::vector<double>> ways(na + 1,
                                          std::vector<double>(static_cast<size_t>(max_sum) + 1));
    ways[0][0] = 1.0;
    for (size_t i = 0; i < n; ++i) {
      for (size_t k = std::min(na, i + 1); k >= 1; --k) {
        std::vector<double>& to = ways[k];
        const std::vector<double>& from = ways[k - 1];
        for (int64_t s = max_sum; s >= rank2[i]; --s) {
          to[static_cast<size_t>(s)] += from[static_cast<size_t>(s - rank2[i])];
        }
      }
    }
    double extreme = 0.0, all = 0.0;
    for (int64_t s = 0; s <= max_sum; ++s) {
      const double w = ways[na][static_cast<size_t>(s)];
      all += w;
      if (std::llabs(s - mean2) >= observed) extreme += w;
    }
    r.p = std::min(1.0, extreme / all);
    r.exact = true;
    return r;
  }
  const double nd = static_cast<double>(n);
  const double var = nad * nbd / 12.0 * ((nd + 1.0) - tie_term / (nd * (nd - 1.0)));
  if (var <= 0.0) {
    r.p = 1.0;  // every value tied
    return r;
  }
  const double z = (static_cast<double>(observed) / 2.0) / std::sqrt(var);
  r.p = std::min(1.0, std::erfc(z / std::sqrt(2.0)));
  return r;
}

Interval WilsonInterval(double successes, double n, double z) {
  const double p = successes / n, z2 = z * z;
  const double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  const double spread = z * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n);
  return {std::clamp(centre - spread, 0.0, 1.0), std::clamp(centre + spread, 0.0, 1.0)};
}

}  // namespace mira::report
