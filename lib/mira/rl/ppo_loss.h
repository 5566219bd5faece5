// The PPO loss of one minibatch and its gradient with respect to the network's outputs
// (logits and values): clipped surrogate, value loss (optionally clipped), entropy bonus and an
// optional KL penalty against the behaviour policy.
#pragma once

#include <span>

namespace mira::rl {

// Coefficients of the loss.
struct PpoLossConfig {
  double clip = 0.2;           // surrogate ratio clip epsilon
  double value_coef = 0.5;     // weight of the value loss
  double value_clip = 0.0;     // clip V's change from the behaviour value to +-value_clip; 0 = off
  double entropy_coef = 0.01;  // weight of the entropy bonus
  double kl_coef = 0.0;        // weight of KL(behaviour || current); 0 = off
};

// What a minibatch's loss came to (means over its samples).
struct PpoLossStats {
  double loss = 0;           // total: policy + value_coef*value - entropy_coef*entropy + kl_coef*kl
  double policy_loss = 0;    // -mean(clipped surrogate)
  double value_loss = 0;     // mean squared error (clipped where value_clip > 0)
  double entropy = 0;        // mean entropy of the current policy
  double kl = 0;             // mean KL(behaviour || current)
  double clip_fraction = 0;  // fraction of samples whose ratio left [1-clip, 1+clip]
};

// One minibatch of `batch` samples. Per sample i: logits[i*A..], value, the action taken, the
// behaviour policy's log-probabilities of every action (old_log_probs[i*A..]), its value, the
// (shaped, normalised) advantage and the return target.
template <typename T>
struct PpoBatchView {
  int batch = 0;
  int num_actions = 0;
  std::span<const T> logits;
  std::span<const T> values;
  std::span<const int> actions;
  std::span<const T> old_log_probs;
  std::span<const T> old_values;
  std::span<const T> advantages;
  std::span<const T> returns;
  // What the means divide by: the whole minibatch's size when these rows are one thread's part
  // of it (the parts' stats and gradients then add up to the minibatch's); 0 = `batch`.
  int normaliser = 0;
};

// Computes the loss and writes dLoss/dlogits (batch*A) and dLoss/dvalues (batch), already divided
// by the minibatch size (the normaliser). `dlogits` and `dvalues` are overwritten.
template <typename T>
PpoLossStats PpoLoss(const PpoBatchView<T>& b, const PpoLossConfig& config, std::span<T> dlogits,
                     std::span<T> dvalues);

}  // namespace mira::rl
