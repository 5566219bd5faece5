#include "mira/nn/init.h"

#include <cmath>
#include <numbers>

#include "mira/core/check.h"
#include "mira/nn/eigen_util.h"

namespace mira::nn {

double StandardNormal(core::Rng& rng) {
  // 1 - u lies in (0, 1], so the logarithm is finite.
  const double u1 = 1.0 - rng.UniformDouble();
  const double u2 = rng.UniformDouble();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

void OrthogonalInit(int rows, int cols, double gain, core::Rng& rng, std::span<double> out) {
  MIRA_CHECK(rows > 0 && cols > 0, "orthogonal init of an empty matrix");
  MIRA_CHECK(out.size() == static_cast<size_t>(rows) * cols, "orthogonal init output size");
  // Work on the tall orientation (m >= n) so the thin Q has orthonormal columns.
  const bool transpose = rows < cols;
  const int m = transpose ? cols : rows;
  const int n = transpose ? rows : cols;
  Mat<double> a(m, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < m; ++i) a(i, j) = StandardNormal(rng);
  }
  const Eigen::HouseholderQR<Mat<double>> qr(a);
  Mat<double> q = qr.householderQ() * Mat<double>::Identity(m, n);
  for (int j = 0; j < n; ++j) {
    if (qr.matrixQR()(j, j) < 0) q.col(j) = -q.col(j);
  }
  MapMat<double> w(out.data(), rows, cols);
  if (transpose) {
    w = gain * q.transpose();
  } else {
    w = gain * q;
  }
}

void NormalisedRowsInit(int rows, int cols, core::Rng& rng, std::span<double> out) {
  MIRA_CHECK(rows > 0 && cols > 0, "normalised-rows init of an empty matrix");
  MIRA_CHECK(out.size() == static_cast<size_t>(rows) * cols, "normalised-rows init output size");
  for (double& v : out) v = StandardNormal(rng);
  for (int r = 0; r < rows; ++r) {
    double sum = 0;
    for (int c = 0; c < cols; ++c) {
      const double v = out[static_cast<size_t>(c) * rows + r];
      sum += v * v;
    }
    const double scale = sum > 0 ? 1.0 / std::sqrt(sum) : 0.0;
    for (int c = 0; c < cols; ++c) out[static_cast<size_t>(c) * rows + r] *= scale;
  }
}

void PyTorchConvInit(int fan_in, core::Rng& rng, std::span<double> out) {
  MIRA_CHECK(fan_in > 0, "conv init needs a positive fan-in");
  const double bound = 1.0 / std::sqrt(static_cast<double>(fan_in));
  for (double& v : out) v = bound * (2.0 * rng.UniformDouble() - 1.0);
}

}  // namespace mira::nn
