#include "mira/nn/optim.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "mira/core/check.h"
#include "mira/core/error.h"
#include "mira/nn/blob.h"
#include "mira/nn/eigen_util.h"

namespace mira::nn {

namespace {

constexpr std::string_view kAdamMagic{"mira.adm", 8};
constexpr uint32_t kAdamVersion = 1;

}  // namespace

// a * b + c, fused where the CPU has FMA (then the compiler would fuse some products and not
// others); without FMA nothing is fused, so either way every element rounds the same.
template <typename T>
inline T MulAdd(T a, T b, T c) {
#ifdef __FMA__
  return std::fma(a, b, c);
#else
  return a * b + c;
#endif
}

template <typename T>
AdamT<T>::AdamT(int num_params, AdamOptions options)
    : options_(options), m_(num_params, T(0)), v_(num_params, T(0)), denom_(num_params, T(0)) {
  MIRA_CHECK(num_params >= 0, "negative parameter count");
}

template <typename T>
void AdamT<T>::Step(std::span<T> params, std::span<const T> grads, double lr) {
  Advance();
  Update(params, grads, lr, 0, m_.size());
}

template <typename T>
void AdamT<T>::Update(std::span<T> params, std::span<const T> grads, double lr, size_t begin,
                      size_t end) {
  MIRA_CHECK(params.size() == m_.size(), "Adam parameter count");
  MIRA_CHECK(grads.size() == m_.size(), "Adam gradient count");
  MIRA_CHECK(step_ > 0, "Adam: Update before Advance");
  MIRA_CHECK(begin <= end && end <= m_.size() && begin % kUpdateAlign == 0,
             "Adam: an update range out of bounds or unaligned");
  const double t = static_cast<double>(step_);
  const T b1 = static_cast<T>(options_.beta1);
  const T b2 = static_cast<T>(options_.beta2);
  const T c1 = static_cast<T>(1.0 - options_.beta1);
  const T c2 = static_cast<T>(1.0 - options_.beta2);
  const T step_size = static_cast<T>(lr / (1.0 - std::pow(options_.beta1, t)));
  const T bias2_sqrt = static_cast<T>(std::sqrt(1.0 - std::pow(options_.beta2, t)));
  const T eps = static_cast<T>(options_.eps);
  const size_t n = end - begin;
  T* m = m_.data() + begin;
  T* v = v_.data() + begin;
  const T* g = grads.data() + begin;
  for (size_t i = 0; i < n; ++i) {
    m[i] = MulAdd(b1, m[i], c1 * g[i]);
    v[i] = MulAdd(b2, v[i], c2 * g[i] * g[i]);
  }
  // Eigen's sqrt is vectorised (a plain loop's std::sqrt is not, because of errno) and exact
  // in both its vector and scalar paths; both buffers are aligned (and so is `begin`).
  using AlignedArr = Eigen::Map<Arr<T>, Eigen::Aligned64>;
  AlignedArr(denom_.data() + begin, static_cast<Eigen::Index>(n)) =
      Eigen::Map<const Arr<T>, Eigen::Aligned64>(v, static_cast<Eigen::Index>(n)).sqrt();
  const T* d = denom_.data() + begin;
  T* p = params.data() + begin;
  for (size_t i = 0; i < n; ++i) p[i] -= step_size * m[i] / (d[i] / bias2_sqrt + eps);
}

template <typename T>
void AdamT<T>::Reset() {
  m_.Assign(m_.size(), T(0));
  v_.Assign(v_.size(), T(0));
  step_ = 0;
}

template <typename T>
std::string AdamT<T>::Save() const {
  BlobWriter out(kAdamMagic, kAdamVersion);
  out.U32(sizeof(T));
  out.U64(m_.size());
  out.U64(static_cast<uint64_t>(step_));
  out.Raw(m_.data(), m_.size() * sizeof(T));
  out.Raw(v_.data(), v_.size() * sizeof(T));
  return out.Finish();
}

template <typename T>
void AdamT<T>::Load(std::string_view blob) {
  BlobReader in(blob, kAdamMagic, kAdamVersion, "Adam state");
  const uint32_t scalar_bytes = in.U32();
  const uint64_t n = in.U64();
  if (n != m_.size()) {
    in.Fail(fmt::format("saved for {} parameters, this optimiser has {}", n, m_.size()));
  }
  const int64_t step = static_cast<int64_t>(in.U64());
  AlignedBuffer<T> m(n), v(n);
  ReadScalars<T>(in, scalar_bytes, m.span());
  ReadScalars<T>(in, scalar_bytes, v.span());
  in.ExpectEnd();
  m_ = std::move(m);
  v_ = std::move(v);
  step_ = step;
}

template <typename T>
double GradSquares(std::span<const T> grads) {
  // Eight lanes in a fixed order: vectorisable, and independent of alignment (unlike a
  // peeling reduction), so threads and runs agree bit for bit.
  constexpr size_t kLanes = 8;
  double lanes[kLanes] = {};
  const size_t n = grads.size();
  size_t i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (size_t j = 0; j < kLanes; ++j) {
      const double g = static_cast<double>(grads[i + j]);
      lanes[j] += g * g;
    }
  }
  for (; i < n; ++i) {
    const double g = static_cast<double>(grads[i]);
    lanes[0] += g * g;
  }
  double sum = 0.0;
  for (double lane : lanes) sum += lane;
  return sum;
}

double ClipFactor(double norm, double max_norm) {
  return max_norm > 0.0 && norm > max_norm ? max_norm / (norm + 1e-6) : 1.0;
}

SpikeLimit::SpikeLimit(double multiple, int window)
    : multiple_(multiple), window_(static_cast<size_t>(std::max(window, 1))) {
  MIRA_CHECK(window >= 1, "a spike limit needs a window of at least one norm");
  norms_.reserve(window_);
}

double SpikeLimit::Limit() const {
  if (multiple_ <= 0.0 || norms_.size() < std::min(static_cast<size_t>(kMinNorms), window_)) {
    return 0.0;
  }
  scratch_.assign(norms_.begin(), norms_.end());
  const size_t n = scratch_.size(), half = n / 2;
  std::nth_element(scratch_.begin(), scratch_.begin() + static_cast<std::ptrdiff_t>(half),
                   scratch_.end());
  double median = scratch_[half];
  if (n % 2 == 0) {
    median =
        0.5 * (median + *std::max_element(scratch_.begin(),
                                          scratch_.begin() + static_cast<std::ptrdiff_t>(half)));
  }
  return multiple_ * median;
}

void SpikeLimit::Record(double norm) {
  if (norms_.size() < window_) {
    norms_.push_back(norm);
    return;
  }
  norms_[next_] = norm;
  next_ = (next_ + 1) % window_;
}

std::vector<double> SpikeLimit::Norms() const {
  std::vector<double> out;
  out.reserve(norms_.size());
  for (size_t k = 0; k < norms_.size(); ++k) out.push_back(norms_[(next_ + k) % norms_.size()]);
  return out;
}

void SpikeLimit::Restore(std::span<const double> norms) {
  if (norms.size() > window_) {
    throw core::RuntimeError(
        fmt::format("{} gradient norms saved for a window of {}", norms.size(), window_));
  }
  for (const double v : norms) {
    if (!std::isfinite(v) || v < 0.0) {
      throw core::RuntimeError(fmt::format("a saved gradient norm is {}", v));
    }
  }
  norms_.assign(norms.begin(), norms.end());
  next_ = 0;
}

LrSchedule LrSchedule::Constant(double lr) { return {Kind::kConstant, lr, lr, 0}; }

LrSchedule LrSchedule::Linear(double initial, double final_lr, int64_t decay_updates) {
  MIRA_CHECK(decay_updates > 0, "a linear schedule needs a positive number of updates");
  return {Kind::kLinear, initial, final_lr, decay_updates};
}

double LrSchedule::At(int64_t update) const {
  switch (kind) {
    case Kind::kConstant: return initial;
    case Kind::kLinear: {
      MIRA_CHECK(decay_updates > 0, "a linear schedule needs a positive number of updates");
      const double frac =
          static_cast<double>(std::clamp<int64_t>(update, 0, decay_updates)) / decay_updates;
      return initial + (final_lr - initial) * frac;
    }
  }
  MIRA_CHECK(false, "unknown schedule kind");
  return initial;
}

template class AdamT<float>;
template class AdamT<double>;
template double GradSquares<float>(std::span<const float>);
template double GradSquares<double>(std::span<const double>);

}  // namespace mira::nn
