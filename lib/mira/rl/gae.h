// Generalised advantage estimation (Schulman et al. 2016) over one env's run of steps.
#pragma once

#include <span>

namespace mira::rl {

// How a step ended its episode, for bootstrapping.
enum class StepEnd : unsigned char {
  kNone,        // the episode goes on: the next step's value bootstraps
  kTerminated,  // a true end: nothing follows (value 0)
  kTruncated,   // cut by the step limit: the value of the final observation bootstraps
};

// Computes advantages and returns (advantage + value) for the steps of one env, in time order.
// `values[t]` is V(s_t); `next_values[t]` is used where the value after step t is not values[t+1]:
// at a truncation (V of the final observation) and at the last step when it has kNone (V of the
// observation the run stopped at). Terminations bootstrap nothing. All spans have the same length,
// except `discounts`: empty, or step t's discount in place of gamma (a semi-MDP's gamma^k for an
// option that lasted k env steps; the trace then decays by discounts[t] * lambda).
void ComputeGae(std::span<const float> rewards, std::span<const float> values,
                std::span<const float> next_values, std::span<const StepEnd> ends, float gamma,
                float lambda, std::span<float> advantages, std::span<float> returns,
                std::span<const float> discounts = {});

}  // namespace mira::rl
