// The policy's categorical distribution over rows of logits: log-softmax, entropy, sampling, and
// the backward passes PPO needs to turn a loss on log-probabilities into dL/dlogits.
//
// Rows are sample-major: row r is logits[r * num_actions, (r + 1) * num_actions). Every
// function is a template on the scalar, instantiated for float and double.
#pragma once

#include <span>

#include "mira/core/rng.h"

namespace mira::nn {

// log_probs = logits - logsumexp(row), computed stably (the row maximum is subtracted first).
template <typename T>
void LogSoftmax(std::span<const T> logits, int num_actions, std::span<T> log_probs);

// Adds dL/dlogits given dL/dlog_probs: dlogits_j += g_j - p_j * sum_k g_k.
template <typename T>
void LogSoftmaxBackward(std::span<const T> log_probs, std::span<const T> dlog_probs,
                        int num_actions, std::span<T> dlogits);

// Per-row entropy H = -sum_j p_j log p_j from log-probabilities (p_j = 0 terms count as 0).
template <typename T>
void Entropy(std::span<const T> log_probs, int num_actions, std::span<T> entropy);

// Adds dL/dlogits given dL/dH per row: dlogits_j += -dH * p_j * (log p_j + H).
template <typename T>
void EntropyBackward(std::span<const T> log_probs, std::span<const T> dentropy, int num_actions,
                     std::span<T> dlogits);

// Draws an index from one row of log-probabilities by inverting the CDF with exactly one
// rng.UniformDouble() (so the stream advances by one draw per sample, whatever the row).
template <typename T>
int SampleCategorical(std::span<const T> log_probs, core::Rng& rng);

// The index of the largest value (the first on ties): the greedy action.
template <typename T>
int Argmax(std::span<const T> values);

}  // namespace mira::nn
