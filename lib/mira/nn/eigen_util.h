// Internal to mira::nn (included by its .cpp files only): Eigen views of flat buffers, so the
// public headers stay free of Eigen. Every nn .cpp gets Eigen through this header only, so the
// warning workaround below precedes the intrinsics headers.
#pragma once

// GCC 12 reports a false -Wmaybe-uninitialized (-Wuninitialized under the sanitizers) inside its
// own AVX-512 intrinsics once Eigen inlines them (GCC PR 105593, fixed in GCC 13); -Werror would
// turn it into a build failure.
// The warning is issued at the intrinsic's own line, so silencing it around the first inclusion
// of those headers (here) silences only them.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ == 12
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#include <Eigen/Core>
#include <Eigen/QR>
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ == 12
#pragma GCC diagnostic pop
#endif

namespace mira::nn {

// Column-major dynamic matrix: a batch of feature vectors is features x samples, and a weight
// matrix out x in.
template <typename T>
using Mat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
// Row-major dynamic matrix.
template <typename T>
using RowMat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <typename T>
using Vec = Eigen::Matrix<T, Eigen::Dynamic, 1>;
template <typename T>
using Arr = Eigen::Array<T, Eigen::Dynamic, 1>;

template <typename T>
using MapMat = Eigen::Map<Mat<T>>;
template <typename T>
using ConstMapMat = Eigen::Map<const Mat<T>>;
template <typename T>
using MapRowMat = Eigen::Map<RowMat<T>>;
template <typename T>
using ConstMapRowMat = Eigen::Map<const RowMat<T>>;
template <typename T>
using MapVec = Eigen::Map<Vec<T>>;
template <typename T>
using ConstMapVec = Eigen::Map<const Vec<T>>;
template <typename T>
using MapArr = Eigen::Map<Arr<T>>;
template <typename T>
using ConstMapArr = Eigen::Map<const Arr<T>>;

}  // namespace mira::nn
