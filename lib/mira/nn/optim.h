// Optimisation: Adam, global gradient-norm clipping and learning-rate schedules.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mira/nn/aligned_buffer.h"

namespace mira::nn {

// Adam's hyper-parameters (defaults as torch.optim.Adam).
struct AdamOptions {
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;  // added to the bias-corrected sqrt(v), as PyTorch does
};

// Adam with bias correction, torch.optim.Adam's update (no weight decay, no amsgrad):
//   m = b1 m + (1 - b1) g;  v = b2 v + (1 - b2) g^2;  t += 1
//   p -= (lr / (1 - b1^t)) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)
// The moments are kept in the parameters' scalar type, like PyTorch's float32 state, in
// 64-byte-aligned buffers and updated with explicit fused multiply-adds where the CPU has them,
// so the rounding is the same for every element and every run wherever params and grads lie.
template <typename T>
class AdamT {
 public:
  // State for `num_params` parameters, moments zero, step count 0.
  explicit AdamT(int num_params, AdamOptions options = {});

  // One update of params in place from grads (both num_params() long) at learning rate lr.
  void Step(std::span<T> params, std::span<const T> grads, double lr);
  // The same step taken by several threads: Advance() once, then Update() on ranges that
  // together cover every parameter, each starting at a multiple of kUpdateAlign. Any such split
  // gives Step's result bit for bit (every element is updated on its own).
  static constexpr size_t kUpdateAlign = 16;
  void Advance() { ++step_; }
  void Update(std::span<T> params, std::span<const T> grads, double lr, size_t begin, size_t end);
  // Forgets the moments and the step count.
  void Reset();

  int num_params() const { return static_cast<int>(m_.size()); }
  // Updates taken so far (t in the bias correction).
  int64_t step_count() const { return step_; }
  const AdamOptions& options() const { return options_; }
  // First and second moment estimates (for tests and diagnostics).
  std::span<const T> first_moment() const { return m_.span(); }
  std::span<const T> second_moment() const { return v_.span(); }

  // The state (moments and step count; not the options, which come from the config) as a
  // versioned binary blob.
  std::string Save() const;
  // Restores a Save() blob; throws core::RuntimeError on a corrupt blob or another parameter
  // count. A blob saved in the other scalar type is converted.
  void Load(std::string_view blob);

 private:
  AdamOptions options_;
  AlignedBuffer<T> m_;
  AlignedBuffer<T> v_;
  AlignedBuffer<T> denom_;  // scratch: sqrt(v)
  int64_t step_ = 0;
};

// The optimiser for training networks.
using Adam = AdamT<float>;

// The sum of squares of grads (the global L2 norm's square), accumulated in double in a fixed
// order (so the result does not depend on the buffer's address or on the thread that computes
// it); a buffer split in parts gives the sum of its parts' values up to rounding.
template <typename T>
double GradSquares(std::span<const T> grads);

// The factor gradient-norm clipping scales every gradient by (as torch.nn.utils.clip_grad_norm_):
// max_norm / (norm + 1e-6) when norm > max_norm, else 1. max_norm <= 0 disables clipping
// (RLlib's "no grad clip").
double ClipFactor(double norm, double max_norm);

// A gradient-norm limit that follows the norms themselves: `multiple` times the median of the
// last `window` norms recorded (before any clipping), so a spike far above the usual norm is cut
// to a usual size while ordinary updates pass untouched (a fixed max_norm below the usual norm
// rescales every update). No limit until kMinNorms norms (or a full window, if smaller) are
// recorded, or when multiple <= 0.
class SpikeLimit {
 public:
  static constexpr int kMinNorms = 10;
  SpikeLimit(double multiple, int window);
  // The limit for the next update (0 = none; ClipFactor's max_norm).
  double Limit() const;
  // Records an update's norm (before clipping); the oldest leaves a full window.
  void Record(double norm);
  int Count() const { return static_cast<int>(norms_.size()); }
  // The recorded norms, oldest first (for checkpoints), and their restoration (at most
  // `window` finite non-negative values, else core::RuntimeError).
  std::vector<double> Norms() const;
  void Restore(std::span<const double> norms);

 private:
  double multiple_;
  size_t window_;
  std::vector<double> norms_;  // a ring once full
  size_t next_ = 0;            // where the next norm goes once full
  mutable std::vector<double> scratch_;
};

// A learning rate as a function of the update count.
struct LrSchedule {
  enum class Kind {
    kConstant,  // initial for ever
    kLinear,    // initial to final_lr linearly over decay_updates updates, then final_lr
  };
  Kind kind = Kind::kConstant;
  double initial = 1e-3;
  double final_lr = 0.0;      // kLinear only
  int64_t decay_updates = 0;  // kLinear only; must be > 0

  // A constant schedule.
  static LrSchedule Constant(double lr);
  // Linear decay from `initial` (update 0) to `final_lr` (update `decay_updates` and after).
  static LrSchedule Linear(double initial, double final_lr, int64_t decay_updates);

  // The learning rate for update number `update` (0-based).
  double At(int64_t update) const;
};

}  // namespace mira::nn
