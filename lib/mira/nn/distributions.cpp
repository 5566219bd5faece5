#include "mira/nn/distributions.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "mira/core/check.h"

namespace mira::nn {

namespace {

size_t Rows(size_t size, int num_actions) {
  MIRA_CHECK(num_actions > 0, "a categorical needs at least one action");
  MIRA_CHECK(size % num_actions == 0, "buffer is not a whole number of rows");
  return size / num_actions;
}

}  // namespace

template <typename T>
void LogSoftmax(std::span<const T> logits, int num_actions, std::span<T> log_probs) {
  MIRA_CHECK(log_probs.size() == logits.size(), "log-softmax output size");
  const size_t rows = Rows(logits.size(), num_actions);
  for (size_t r = 0; r < rows; ++r) {
    const T* z = logits.data() + r * num_actions;
    T* out = log_probs.data() + r * num_actions;
    T max = z[0];
    for (int j = 1; j < num_actions; ++j) max = std::max(max, z[j]);
    T sum = 0;
    for (int j = 0; j < num_actions; ++j) sum += std::exp(z[j] - max);
    const T log_norm = max + std::log(sum);
    for (int j = 0; j < num_actions; ++j) out[j] = z[j] - log_norm;
  }
}

template <typename T>
void LogSoftmaxBackward(std::span<const T> log_probs, std::span<const T> dlog_probs,
                        int num_actions, std::span<T> dlogits) {
  MIRA_CHECK(dlog_probs.size() == log_probs.size(), "log-softmax gradient size");
  MIRA_CHECK(dlogits.size() == log_probs.size(), "log-softmax logits gradient size");
  const size_t rows = Rows(log_probs.size(), num_actions);
  for (size_t r = 0; r < rows; ++r) {
    const T* lp = log_probs.data() + r * num_actions;
    const T* g = dlog_probs.data() + r * num_actions;
    T* out = dlogits.data() + r * num_actions;
    T g_sum = 0;
    for (int j = 0; j < num_actions; ++j) g_sum += g[j];
    for (int j = 0; j < num_actions; ++j) out[j] += g[j] - std::exp(lp[j]) * g_sum;
  }
}

template <typename T>
void Entropy(std::span<const T> log_probs, int num_actions, std::span<T> entropy) {
  const size_t rows = Rows(log_probs.size(), num_actions);
  MIRA_CHECK(entropy.size() == rows, "entropy output size");
  for (size_t r = 0; r < rows; ++r) {
    const T* lp = log_probs.data() + r * num_actions;
    T h = 0;
    for (int j = 0; j < num_actions; ++j) {
      const T p = std::exp(lp[j]);
      if (p > 0) h -= p * lp[j];  // skips 0 * -inf from masked actions
    }
    entropy[r] = h;
  }
}

template <typename T>
void EntropyBackward(std::span<const T> log_probs, std::span<const T> dentropy, int num_actions,
                     std::span<T> dlogits) {
  const size_t rows = Rows(log_probs.size(), num_actions);
  MIRA_CHECK(dentropy.size() == rows, "entropy gradient size");
  MIRA_CHECK(dlogits.size() == log_probs.size(), "entropy logits gradient size");
  for (size_t r = 0; r < rows; ++r) {
    const T* lp = log_probs.data() + r * num_actions;
    T* out = dlogits.data() + r * num_actions;
    T h = 0;
    for (int j = 0; j < num_actions; ++j) {
      const T p = std::exp(lp[j]);
      if (p > 0) h -= p * lp[j];
    }
    for (int j = 0; j < num_actions; ++j) {
      const T p = std::exp(lp[j]);
      if (p > 0) out[j] -= dentropy[r] * p * (lp[j] + h);
    }
  }
}

template <typename T>
int SampleCategorical(std::span<const T> log_probs, core::Rng& rng) {
  MIRA_CHECK(!log_probs.empty(), "sampling from an empty distribution");
  const double u = rng.UniformDouble();
  double cdf = 0.0;
  int last_possible = -1;
  for (size_t j = 0; j < log_probs.size(); ++j) {
    const double p = std::exp(static_cast<double>(log_probs[j]));
    if (p <= 0.0) continue;
    last_possible = static_cast<int>(j);
    cdf += p;
    if (u < cdf) return last_possible;
  }
  // Rounding can leave the total a hair below u; the mass then belongs to the last action.
  MIRA_CHECK(last_possible >= 0, "every action has probability zero");
  return last_possible;
}

template <typename T>
int Argmax(std::span<const T> values) {
  MIRA_CHECK(!values.empty(), "argmax of nothing");
  int best = 0;
  for (size_t j = 1; j < values.size(); ++j) {
    if (values[j] > values[best]) best = static_cast<int>(j);
  }
  return best;
}

#define MIRA_NN_INSTANTIATE_DISTRIBUTIONS(T)                                                      \
  template void LogSoftmax<T>(std::span<const T>, int, std::span<T>);                             \
  template void LogSoftmaxBackward<T>(std::span<const T>, std::span<const T>, int, std::span<T>); \
  template void Entropy<T>(std::span<const T>, int, std::span<T>);                                \
  template void EntropyBackward<T>(std::span<const T>, std::span<const T>, int, std::span<T>);    \
  template int SampleCategorical<T>(std::span<const T>, core::Rng&);                              \
  template int Argmax<T>(std::span<const T>);

MIRA_NN_INSTANTIATE_DISTRIBUTIONS(float)
MIRA_NN_INSTANTIATE_DISTRIBUTIONS(double)

}  // namespace mira::nn
