// Policy distillation towards a teacher (LLM4Teach): coef times the mean, over a minibatch, of
// the cross-entropy between the teacher's action distribution p and the policy π = softmax(z),
// H(p, π) = -Σ_a p_a log π_a, and its gradient (Σ_a p_a) π - p with respect to the logits z.
#pragma once

#include <cstdint>
#include <span>

namespace mira::rl {

// The loss over `batch` rows of `num_actions` logits; rows whose `mask` is 0 add nothing (they
// still count in the mean). Adds the gradient, already divided by the mean's count, to
// `dlogits`. The mean is over `normaliser` rows (the whole minibatch, when these rows are one
// thread's part of it); 0 = `batch`.
template <typename T>
double DistillationLoss(int batch, int num_actions, std::span<const T> logits,
                        std::span<const T> targets, std::span<const uint8_t> mask, double coef,
                        std::span<T> dlogits, int normaliser = 0);

}  // namespace mira::rl
