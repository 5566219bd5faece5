#include "mira/rl/gae.h"

#include "mira/core/check.h"

namespace mira::rl {

void ComputeGae(std::span<const float> rewards, std::span<const float> values,
                std::span<const float> next_values, std::span<const StepEnd> ends, float gamma,
                float lambda, std::span<float> advantages, std::span<float> returns,
                std::span<const float> discounts) {
  const size_t n = rewards.size();
  MIRA_CHECK(values.size() == n && next_values.size() == n && ends.size() == n &&
                 advantages.size() == n && returns.size() == n,
             "GAE spans differ in length");
  MIRA_CHECK(discounts.empty() || discounts.size() == n, "GAE discounts differ in length");
  float running = 0.0f;  // the advantage of step t+1, discounted into step t
  for (size_t i = n; i-- > 0;) {
    float next_value = 0.0f;
    bool continues = false;  // whether step i+1 belongs to the same episode
    switch (ends[i]) {
      case StepEnd::kTerminated: break;
      case StepEnd::kTruncated: next_value = next_values[i]; break;
      case StepEnd::kNone:
        continues = i + 1 < n;
        next_value = continues ? values[i + 1] : next_values[i];
        break;
    }
    const float g = discounts.empty() ? gamma : discounts[i];
    const float delta = rewards[i] + g * next_value - values[i];
    running = delta + (continues ? g * lambda * running : 0.0f);
    advantages[i] = running;
    returns[i] = running + values[i];
  }
}

}  // namespace mira::rl
