// Parameter initialisation as in PPO practice (Engstrom et al. 2020, "Implementation Matters";
// the CleanRL and SB3 defaults): orthogonal weights scaled by a gain, zero biases.
#pragma once

#include <span>

#include "mira/core/rng.h"

namespace mira::nn {

// Gain of hidden layers followed by ReLU or tanh, and of convolutions.
inline constexpr double kHiddenGain = 1.4142135623730951;  // sqrt(2)
// Gain of the policy's output layer: near-uniform initial policy, so early exploration is even.
inline constexpr double kPolicyGain = 0.01;
// Gain of the value head's output layer.
inline constexpr double kValueGain = 1.0;

// One standard normal draw (Box-Muller from two rng.UniformDouble() calls).
double StandardNormal(core::Rng& rng);

// Fills out (rows x cols, column-major) with gain times a random semi-orthogonal matrix, as
// torch.nn.init.orthogonal_: QR of a Gaussian matrix with the signs of R's diagonal folded into
// Q, so the result is uniform (Haar). Rows are orthonormal when rows <= cols, columns
// otherwise. Computed in double, so float and double networks start from the same values.
void OrthogonalInit(int rows, int cols, double gain, core::Rng& rng, std::span<double> out);

// torch-ac's Linear init (the Python MiniGrid reference): N(0, 1) values with each row (output
// unit) scaled to unit length. `out` is rows x cols, column-major, as above.
void NormalisedRowsInit(int rows, int cols, core::Rng& rng, std::span<double> out);

// PyTorch's default Conv2d init (kaiming_uniform with a = sqrt(5) for weights, and the same
// bound for biases): U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for every value of `out`.
void PyTorchConvInit(int fan_in, core::Rng& rng, std::span<double> out);

}  // namespace mira::nn
