#include "mira/nn/layers.h"

#include <algorithm>
#include <limits>
#include <type_traits>

#include "mira/core/check.h"
#include "mira/nn/eigen_util.h"

namespace mira::nn {

ImageShape Conv2dShape::Out() const {
  const int h = (in.height + 2 * padding - kernel) / stride + 1;
  const int w = (in.width + 2 * padding - kernel) / stride + 1;
  return {h, w, out_channels};
}

bool Conv2dShape::PatchesAreInput() const {
  if (padding != 0) return false;
  if (kernel == 1 && stride == 1) return true;
  return kernel == in.height && kernel == in.width;
}

int64_t Conv2dShape::ColsSize(int batch) const {
  if (PatchesAreInput()) return 0;
  const ImageShape out = Out();
  return static_cast<int64_t>(batch) * out.height * out.width * PatchSize();
}

ImageShape MaxPool2dShape::Out() const {
  return {(in.height - kernel) / stride + 1, (in.width - kernel) / stride + 1, in.channels};
}

namespace {

// Calls visit(patch_row, input_offset, length) for every run of a patch that lies inside the
// image and fill(patch_row, length) for every run in the zero padding, walking the patches of
// `batch` images in the order of the patch matrix (sample, output row, output column) and each
// patch in (kernel row, kernel column, channel) order. Im2Col and Col2Im share it so they agree.
template <typename Visit, typename Fill>
void ForEachPatchRun(const Conv2dShape& s, int batch, Visit visit, Fill fill) {
  const ImageShape out = s.Out();
  const int c = s.in.channels;
  const int row_len = s.kernel * c;
  const int64_t in_size = s.in.Size();
  int64_t col = 0;
  for (int n = 0; n < batch; ++n) {
    const int64_t image = n * in_size;
    for (int oh = 0; oh < out.height; ++oh) {
      const int ih0 = oh * s.stride - s.padding;
      for (int ow = 0; ow < out.width; ++ow) {
        const int iw0 = ow * s.stride - s.padding;
        const bool inside_w = iw0 >= 0 && iw0 + s.kernel <= s.in.width;
        for (int ki = 0; ki < s.kernel; ++ki, col += row_len) {
          const int ih = ih0 + ki;
          if (ih < 0 || ih >= s.in.height) {
            fill(col, row_len);
          } else if (inside_w) {
            // The whole kernel row is one contiguous run of the HWC image.
            visit(col, image + (static_cast<int64_t>(ih) * s.in.width + iw0) * c, row_len);
          } else {
            for (int kj = 0; kj < s.kernel; ++kj) {
              const int iw = iw0 + kj;
              if (iw < 0 || iw >= s.in.width) {
                fill(col + kj * c, c);
              } else {
                visit(col + kj * c, image + (static_cast<int64_t>(ih) * s.in.width + iw) * c, c);
              }
            }
          }
        }
      }
    }
  }
}

// Copies a short run (a patch row: a few to a few dozen values) with 32-byte vector moves, the
// last one overlapping, instead of a memmove call per run.
template <typename T>
inline void CopyRun(const T* __restrict src, int len, T* __restrict dst) {
  typedef T V32 __attribute__((vector_size(32), aligned(alignof(T)), may_alias));
  constexpr int kLanes = 32 / static_cast<int>(sizeof(T));
  if (len < kLanes) {
    for (int j = 0; j < len; ++j) dst[j] = src[j];
    return;
  }
  int j = 0;
  for (; j + kLanes < len; j += kLanes) {
    *reinterpret_cast<V32*>(dst + j) = *reinterpret_cast<const V32*>(src + j);
  }
  *reinterpret_cast<V32*>(dst + len - kLanes) = *reinterpret_cast<const V32*>(src + len - kLanes);
}

template <typename T>
void Im2Col(const Conv2dShape& s, int batch, const T* x, T* cols) {
  ForEachPatchRun(
      s, batch, [&](int64_t col, int64_t in, int len) { CopyRun(x + in, len, cols + col); },
      [&](int64_t col, int len) { std::fill_n(cols + col, len, T(0)); });
}

template <typename T>
void Col2ImAdd(const Conv2dShape& s, int batch, const T* dcols, T* dx) {
  ForEachPatchRun(
      s, batch,
      [&](int64_t col, int64_t in, int len) {
        for (int j = 0; j < len; ++j) dx[in + j] += dcols[col + j];
      },
      [](int64_t, int) {});
}

// --- Direct convolution -------------------------------------------------------------------
// For small patches (the 2x2x3 first layer: K = 12) im2col + GEMM spends most of its time
// copying and packing, and Eigen's kernel is poor at such a short inner dimension. The direct
// kernels below read patch values straight from the HWC input ("implicit GEMM") and keep a
// block of outputs in vector registers: all out_channels of kP pixels for the forward pass, all
// out_channels of a chunk of patch entries for the weight gradient.

// One vector register of the target as a GCC/Clang vector of T: 64 bytes under AVX-512, 32
// under AVX/AVX2, 16 otherwise, with the number of such registers. A vector wider than the
// target's registers is split by the compiler, but through the stack: on an AVX2 machine a
// 64-byte vector made the direct kernels spill on every multiply-add and run several times
// slower than Eigen's GEMM. Only ever used inside functions (never passed by value), so the ABI
// does not depend on the target. Lanes are independent in every kernel below and each output
// sums its terms in the same order at any width, so the width changes speed, not results (but
// which shapes take a direct kernel depends on it).
#if defined(__AVX512F__)
constexpr int kVectorBytes = 64;
constexpr int kVectorRegisters = 32;
#elif defined(__AVX__)
constexpr int kVectorBytes = 32;
constexpr int kVectorRegisters = 16;
#else
constexpr int kVectorBytes = 16;
constexpr int kVectorRegisters = 16;
#endif
template <typename T>
struct Simd {
  static constexpr int kLanes = kVectorBytes / static_cast<int>(sizeof(T));
  typedef T V __attribute__((vector_size(kVectorBytes), aligned(alignof(T)), may_alias));
};
// Registers a kernel may hold accumulators and operands in.
constexpr bool kManyRegisters = kVectorRegisters >= 32;

// --- GEMM without heap allocation ----------------------------------------------------------
// Eigen packs a product's operands into blocks of at most depth x rows and depth x cols values,
// on the stack up to EIGEN_STACK_ALLOCATION_LIMIT (128 KB) and on the heap beyond. Splitting
// every product so that depth x max(rows, cols) stays within that keeps Forward and Backward
// allocation-free at any batch size (the split is a function of the shapes only, so results
// stay deterministic). The depth is split first (a block's inner dimension is capped by the L1
// cache anyway); the columns only when even a depth of kMinDepth would not fit.
constexpr Eigen::Index kGemmBlockBytes = 128 * 1024;
constexpr Eigen::Index kMinDepth = 64;

// c = a * b (accumulate false) or c += a * b, for Eigen expressions a (m x k) and b (k x n).
template <typename Dst, typename Lhs, typename Rhs>
void Gemm(Dst&& c, const Lhs& a, const Rhs& b, bool accumulate) {
  using Scalar = typename std::decay_t<Dst>::Scalar;
  const Eigen::Index m = c.rows(), n = c.cols(), k = a.cols();
  if (m == 0 || n == 0) return;
  if (k == 0) {
    if (!accumulate) c.setZero();
    return;
  }
  const Eigen::Index elems = kGemmBlockBytes / static_cast<Eigen::Index>(sizeof(Scalar));
  Eigen::Index k_step = std::min(k, elems / std::max(m, n));
  Eigen::Index n_step = n;
  if (k_step < std::min(k, kMinDepth)) {
    k_step = std::min(k, std::max<Eigen::Index>(1, std::min(kMinDepth, elems / m)));
    n_step = std::min(n, std::max<Eigen::Index>(1, elems / k_step));
  }
  for (Eigen::Index p = 0; p < k; p += k_step) {
    const Eigen::Index kw = std::min(k_step, k - p);
    for (Eigen::Index j = 0; j < n; j += n_step) {
      const Eigen::Index nw = std::min(n_step, n - j);
      auto dst = c.middleCols(j, nw);
      if (p == 0 && !accumulate) {
        dst.noalias() = a.middleCols(p, kw) * b.block(p, j, kw, nw);
      } else {
        dst.noalias() += a.middleCols(p, kw) * b.block(p, j, kw, nw);
      }
    }
  }
}

// db[o] += sum_j dy[j * rows + o]. A fixed summation order (partial sums over blocks of columns,
// vectorised across rows) rather than Eigen's rowwise().sum(), whose result depends on db's
// address (a scalar prologue up to the first aligned element), which would make gradients
// differ between runs whose buffers happen to land differently.
template <typename T, int kVecs>
void AddRowSumsVec(const T* dy, int64_t cols, T* db) {
  using V = typename Simd<T>::V;
  constexpr int kLanes = Simd<T>::kLanes;
  constexpr int kRows = kVecs * kLanes;
  constexpr int64_t kCols = 64;  // columns per partial sum: float error ~ (64 + cols / 64) eps
  V total[kVecs] = {};
  for (int64_t c0 = 0; c0 < cols; c0 += kCols) {
    const int64_t c1 = std::min(cols, c0 + kCols);
    V part[kVecs] = {};
    for (int64_t j = c0; j < c1; ++j) {
      for (int v = 0; v < kVecs; ++v)
        part[v] += *reinterpret_cast<const V*>(dy + j * kRows + v * kLanes);
    }
    for (int v = 0; v < kVecs; ++v) total[v] += part[v];
  }
  for (int v = 0; v < kVecs; ++v) {
    V* out = reinterpret_cast<V*>(db + v * kLanes);
    *out += total[v];
  }
}

template <typename T>
void AddRowSums(const T* dy, int rows, int64_t cols, T* db) {
  constexpr int kLanes = Simd<T>::kLanes;
  if (rows % kLanes == 0) {
    switch (rows / kLanes) {
      case 1: AddRowSumsVec<T, 1>(dy, cols, db); return;
      case 2: AddRowSumsVec<T, 2>(dy, cols, db); return;
      case 4: AddRowSumsVec<T, 4>(dy, cols, db); return;
      default: break;
    }
  }
  constexpr int kRows = 64;      // rows per pass, accumulated on the stack
  constexpr int64_t kCols = 64;  // as above
  for (int r0 = 0; r0 < rows; r0 += kRows) {
    const int nr = std::min(kRows, rows - r0);
    T total[kRows] = {};
    for (int64_t c0 = 0; c0 < cols; c0 += kCols) {
      const int64_t c1 = std::min(cols, c0 + kCols);
      T part[kRows] = {};
      for (int64_t j = c0; j < c1; ++j) {
        const T* col = dy + j * rows + r0;
        for (int r = 0; r < nr; ++r) part[r] += col[r];
      }
      for (int r = 0; r < nr; ++r) total[r] += part[r];
    }
    for (int r = 0; r < nr; ++r) db[r0 + r] += total[r];
  }
}

constexpr int kMaxDirectPatch = 256;  // patch entries (offset table on the stack)
// Measured at batch 256 (one AVX-512 core): the direct forward beats im2col + GEMM on every
// shape of our networks (2x2x3 -> 16: 3x, 2x2x16 -> 32: 1.8x, 8x8x3 -> 16: 2x, 2x2x32 -> 64:
// equal), but the direct weight gradient only for short patches (2x2x3: 3x); for 2x2x16 and
// beyond Eigen's GEMM on the patch matrix is faster.
constexpr int kDirectWeightGradMaxPatch = 32;

// Number of output-channel vectors when the direct forward kernel applies, else 0.
template <typename T>
int DirectForwardVecs(const Conv2dShape& s) {
  constexpr int kLanes = Simd<T>::kLanes;
  if (s.padding != 0 || s.out_channels % kLanes != 0) return 0;
  if (s.PatchSize() > kMaxDirectPatch) return 0;
  const int vecs = s.out_channels / kLanes;
  return vecs == 1 || vecs == 2 || vecs == 4 ? vecs : 0;
}

// Number of output-channel vectors when the direct weight-gradient kernel applies, else 0.
template <typename T>
int DirectWeightGradVecs(const Conv2dShape& s) {
  return s.PatchSize() <= kDirectWeightGradMaxPatch ? DirectForwardVecs<T>(s) : 0;
}

// Offsets of the patch entries (kernel row, kernel column, channel) from a patch's corner.
inline void PatchOffsets(const Conv2dShape& s, int* koff) {
  const int c = s.in.channels;
  for (int ki = 0; ki < s.kernel; ++ki) {
    for (int kj = 0; kj < s.kernel; ++kj) {
      for (int ch = 0; ch < c; ++ch)
        koff[(ki * s.kernel + kj) * c + ch] = (ki * s.in.width + kj) * c + ch;
    }
  }
}

// Calls visit(p, corner) for every output pixel p (sample, row, column order) with the input
// offset of its patch's corner. The shape is copied into locals so the loop bounds stay in
// registers whatever visit writes.
template <typename Visit>
inline void ForEachPixel(const Conv2dShape& s, int batch, Visit visit) {
  const ImageShape out = s.Out();
  const int64_t row_step = static_cast<int64_t>(s.stride) * s.in.width * s.in.channels;
  const int64_t col_step = static_cast<int64_t>(s.stride) * s.in.channels;
  const int64_t image_size = s.in.Size();
  const int out_h = out.height, out_w = out.width;
  int64_t p = 0;
  for (int n = 0; n < batch; ++n) {
    int64_t row = n * image_size;
    for (int oh = 0; oh < out_h; ++oh, row += row_step) {
      int64_t at = row;
      for (int ow = 0; ow < out_w; ++ow, ++p, at += col_step) visit(p, at);
    }
  }
}

// y[j] = b + W patch_j for kP pixels whose patches start at corner[j]. W is stored patch-entry
// major (w[k * out + o]), so one vector load of a weight row serves every pixel of the block.
template <typename T, int kVecs, int kP, bool kRelu>
inline void DirectConvPixels(const T* const* corner, const int* koff, int k_size, const T* wt,
                             const T* bias, T* y) {
  using V = typename Simd<T>::V;
  constexpr int kLanes = Simd<T>::kLanes;
  constexpr int kOut = kVecs * kLanes;
  V acc[kP][kVecs];
  for (int v = 0; v < kVecs; ++v) {
    const V b = *reinterpret_cast<const V*>(bias + v * kLanes);
    for (int j = 0; j < kP; ++j) acc[j][v] = b;
  }
  for (int k = 0; k < k_size; ++k) {
    V w[kVecs];
    for (int v = 0; v < kVecs; ++v) w[v] = *reinterpret_cast<const V*>(wt + k * kOut + v * kLanes);
    const int off = koff[k];
    for (int j = 0; j < kP; ++j) {
      const T xv = corner[j][off];
      for (int v = 0; v < kVecs; ++v) acc[j][v] += w[v] * xv;
    }
  }
  for (int j = 0; j < kP; ++j) {
    for (int v = 0; v < kVecs; ++v) {
      if constexpr (kRelu) acc[j][v] = acc[j][v] > V{} ? acc[j][v] : V{};
      *reinterpret_cast<V*>(y + j * kOut + v * kLanes) = acc[j][v];
    }
  }
}

template <typename T, int kVecs, bool kRelu>
void DirectConvForward(const Conv2dShape& s, int batch, const T* x, const T* w, const T* b, T* y) {
  // Pixels per block: kP * kVecs accumulators + kVecs weights + 1 broadcast within the
  // registers (8, 12, 16 accumulators with 32 registers; 8, 12, 8 with 16).
  constexpr int kP = kVecs == 1 ? 8 : kVecs == 2 ? 6 : kManyRegisters ? 4 : 2;
  constexpr int kOut = kVecs * Simd<T>::kLanes;
  const int k_size = s.PatchSize();
  int koff[kMaxDirectPatch];
  PatchOffsets(s, koff);
  const T* corner[kP];
  int filled = 0;
  T* out = y;
  ForEachPixel(s, batch, [&](int64_t, int64_t at) {
    corner[filled++] = x + at;
    if (filled == kP) {
      DirectConvPixels<T, kVecs, kP, kRelu>(corner, koff, k_size, w, b, out);
      out += kP * kOut;
      filled = 0;
    }
  });
  for (int j = 0; j < filled; ++j) {
    DirectConvPixels<T, kVecs, 1, kRelu>(corner + j, koff, k_size, w, b, out + j * kOut);
  }
}

// dw += dy^T patches and db += sum of dy, a chunk of kChunk patch entries at a time with every
// output channel in registers; partial sums over blocks of pixels keep the float error near
// that of a GEMM.
template <typename T, int kVecs, int kChunk>
void DirectConvWeightGrad(const Conv2dShape& s, int batch, const T* x, const T* dy, T* dw, T* db) {
  using V = typename Simd<T>::V;
  constexpr int kLanes = Simd<T>::kLanes;
  constexpr int kOut = kVecs * kLanes;
  constexpr int64_t kBlock = 256;  // pixels per partial sum
  const int k_size = s.PatchSize();
  // Entries past the patch repeat entry 0: the kernel stays fully unrolled and the extra
  // accumulators are dropped.
  int koff[kMaxDirectPatch + kChunk];
  PatchOffsets(s, koff);
  for (int k = k_size; k < k_size + kChunk; ++k) koff[k] = 0;
  for (int k0 = 0; k0 < k_size; k0 += kChunk) {
    const bool with_bias = k0 == 0;  // the bias sum rides along with the first chunk
    alignas(64) T total[(kChunk + 1) * kOut] = {};
    V acc[kChunk + 1][kVecs];
    auto flush = [&] {
      for (int k = 0; k <= kChunk; ++k) {
        for (int v = 0; v < kVecs; ++v) {
          V* t = reinterpret_cast<V*>(total + k * kOut + v * kLanes);
          *t += acc[k][v];
          acc[k][v] = V{};
        }
      }
    };
    for (int k = 0; k <= kChunk; ++k) {
      for (int v = 0; v < kVecs; ++v) acc[k][v] = V{};
    }
    int off[kChunk];
    for (int k = 0; k < kChunk; ++k) off[k] = koff[k0 + k];
    int64_t left = kBlock;
    ForEachPixel(s, batch, [&](int64_t p, int64_t at) {
      const T* patch = x + at;
      V g[kVecs];
      for (int v = 0; v < kVecs; ++v)
        g[v] = *reinterpret_cast<const V*>(dy + p * kOut + v * kLanes);
      for (int k = 0; k < kChunk; ++k) {
        const T xv = patch[off[k]];
        for (int v = 0; v < kVecs; ++v) acc[k][v] += g[v] * xv;
      }
      if (with_bias) {
        for (int v = 0; v < kVecs; ++v) acc[kChunk][v] += g[v];
      }
      if (--left == 0) {
        flush();
        left = kBlock;
      }
    });
    flush();
    const int kc = std::min(kChunk, k_size - k0);
    for (int k = 0; k < kc; ++k) {
      for (int o = 0; o < kOut; ++o) dw[(k0 + k) * kOut + o] += total[k * kOut + o];
    }
    if (with_bias) {
      for (int o = 0; o < kOut; ++o) db[o] += total[kChunk * kOut + o];
    }
  }
}

template <typename T, bool kRelu>
void DirectConvForwardDispatch(int vecs, const Conv2dShape& s, int batch, const T* x, const T* w,
                               const T* b, T* y) {
  switch (vecs) {
    case 1: DirectConvForward<T, 1, kRelu>(s, batch, x, w, b, y); return;
    case 2: DirectConvForward<T, 2, kRelu>(s, batch, x, w, b, y); return;
    case 4: DirectConvForward<T, 4, kRelu>(s, batch, x, w, b, y); return;
  }
  MIRA_CHECK(false, "no direct convolution kernel for this width");
}

template <typename T>
void DirectConvWeightGradDispatch(int vecs, const Conv2dShape& s, int batch, const T* x,
                                  const T* dy, T* dw, T* db) {
  // Patch entries per pass: (kChunk + 1) * vecs accumulators + vecs gradients within the
  // registers.
  const bool short_patch = s.PatchSize() <= 12;
  switch (vecs) {
    case 1:
      if (short_patch || !kManyRegisters) {
        DirectConvWeightGrad<T, 1, 12>(s, batch, x, dy, dw, db);
      } else {
        DirectConvWeightGrad<T, 1, 24>(s, batch, x, dy, dw, db);
      }
      return;
    case 2: DirectConvWeightGrad<T, 2, kManyRegisters ? 12 : 5>(s, batch, x, dy, dw, db); return;
    case 4: DirectConvWeightGrad<T, 4, kManyRegisters ? 6 : 2>(s, batch, x, dy, dw, db); return;
  }
  MIRA_CHECK(false, "no direct convolution kernel for this width");
}

}  // namespace

template <typename T>
void LinearForward(const LinearShape& s, int batch, std::span<const T> x, std::span<const T> w,
                   std::span<const T> b, std::span<T> y) {
  MIRA_CHECK(x.size() == static_cast<size_t>(batch) * s.in, "Linear input size");
  MIRA_CHECK(w.size() == static_cast<size_t>(s.out) * s.in, "Linear weight size");
  MIRA_CHECK(b.size() == static_cast<size_t>(s.out), "Linear bias size");
  MIRA_CHECK(y.size() == static_cast<size_t>(batch) * s.out, "Linear output size");
  if (batch == 0) return;
  // A Linear layer is a 1x1 convolution of a 1x1 image with `in` channels: the direct kernel
  // beats the GEMM here too when its width fits.
  const Conv2dShape as_conv{{1, 1, s.in}, s.out, 1, 1, 0};
  if (const int vecs = DirectForwardVecs<T>(as_conv); vecs > 0) {
    DirectConvForwardDispatch<T, false>(vecs, as_conv, batch, x.data(), w.data(), b.data(),
                                        y.data());
    return;
  }
  MapMat<T> out(y.data(), s.out, batch);
  out.colwise() = ConstMapVec<T>(b.data(), s.out);
  Gemm(out, ConstMapMat<T>(w.data(), s.out, s.in), ConstMapMat<T>(x.data(), s.in, batch), true);
}

template <typename T>
void LinearBackward(const LinearShape& s, int batch, std::span<const T> x, std::span<const T> w,
                    std::span<const T> dy, std::span<T> dw, std::span<T> db, std::span<T> dx) {
  MIRA_CHECK(x.size() == static_cast<size_t>(batch) * s.in, "Linear input size");
  MIRA_CHECK(w.size() == static_cast<size_t>(s.out) * s.in, "Linear weight size");
  MIRA_CHECK(dy.size() == static_cast<size_t>(batch) * s.out, "Linear output gradient size");
  MIRA_CHECK(dw.size() == w.size(), "Linear weight gradient size");
  MIRA_CHECK(db.size() == static_cast<size_t>(s.out), "Linear bias gradient size");
  MIRA_CHECK(dx.empty() || dx.size() == x.size(), "Linear input gradient size");
  if (batch == 0) return;
  const ConstMapMat<T> grad_out(dy.data(), s.out, batch);
  Gemm(MapMat<T>(dw.data(), s.out, s.in), grad_out,
       ConstMapMat<T>(x.data(), s.in, batch).transpose(), true);
  AddRowSums(dy.data(), s.out, batch, db.data());
  if (!dx.empty()) {
    Gemm(MapMat<T>(dx.data(), s.in, batch), ConstMapMat<T>(w.data(), s.out, s.in).transpose(),
         grad_out, true);
  }
}

namespace {

template <typename T, bool kRelu>
void Conv2dForwardImpl(const Conv2dShape& s, int batch, std::span<const T> x, std::span<const T> w,
                       std::span<const T> b, std::span<T> cols, std::span<T> y) {
  const ImageShape out = s.Out();
  MIRA_CHECK(out.height > 0 && out.width > 0, "Conv2d output is empty");
  MIRA_CHECK(x.size() == static_cast<size_t>(batch) * s.in.Size(), "Conv2d input size");
  MIRA_CHECK(w.size() == static_cast<size_t>(s.WeightSize()), "Conv2d weight size");
  MIRA_CHECK(b.size() == static_cast<size_t>(s.out_channels), "Conv2d bias size");
  MIRA_CHECK(y.size() == static_cast<size_t>(batch) * out.Size(), "Conv2d output size");
  MIRA_CHECK(cols.size() >= static_cast<size_t>(s.ColsSize(batch)), "Conv2d patch scratch size");
  if (batch == 0) return;
  if (const int vecs = DirectForwardVecs<T>(s); vecs > 0) {
    DirectConvForwardDispatch<T, kRelu>(vecs, s, batch, x.data(), w.data(), b.data(), y.data());
    return;
  }
  const int64_t pixels = static_cast<int64_t>(batch) * out.height * out.width;
  const T* patches = x.data();
  if (!s.PatchesAreInput()) {
    Im2Col(s, batch, x.data(), cols.data());
    patches = cols.data();
  }
  MapMat<T> result(y.data(), s.out_channels, pixels);
  result.colwise() = ConstMapVec<T>(b.data(), s.out_channels);
  Gemm(result, ConstMapMat<T>(w.data(), s.out_channels, s.PatchSize()),
       ConstMapMat<T>(patches, s.PatchSize(), pixels), true);
  if constexpr (kRelu) Relu<T>(y);
}

}  // namespace

template <typename T>
void Conv2dForward(const Conv2dShape& s, int batch, std::span<const T> x, std::span<const T> w,
                   std::span<const T> b, std::span<T> cols, std::span<T> y) {
  Conv2dForwardImpl<T, false>(s, batch, x, w, b, cols, y);
}

template <typename T>
void Conv2dReluForward(const Conv2dShape& s, int batch, std::span<const T> x, std::span<const T> w,
                       std::span<const T> b, std::span<T> cols, std::span<T> y) {
  Conv2dForwardImpl<T, true>(s, batch, x, w, b, cols, y);
}

template <typename T>
void Conv2dBackward(const Conv2dShape& s, int batch, std::span<const T> x, std::span<T> cols,
                    std::span<const T> w, std::span<const T> dy, std::span<T> dw, std::span<T> db,
                    std::span<T> dcols, std::span<T> dx) {
  const ImageShape out = s.Out();
  MIRA_CHECK(x.size() == static_cast<size_t>(batch) * s.in.Size(), "Conv2d input size");
  MIRA_CHECK(cols.size() >= static_cast<size_t>(s.ColsSize(batch)), "Conv2d patch size");
  MIRA_CHECK(w.size() == static_cast<size_t>(s.WeightSize()), "Conv2d weight size");
  MIRA_CHECK(dy.size() == static_cast<size_t>(batch) * out.Size(), "Conv2d output gradient size");
  MIRA_CHECK(dw.size() == w.size(), "Conv2d weight gradient size");
  MIRA_CHECK(db.size() == static_cast<size_t>(s.out_channels), "Conv2d bias gradient size");
  MIRA_CHECK(dx.empty() || dx.size() == x.size(), "Conv2d input gradient size");
  MIRA_CHECK(dx.empty() || dcols.size() >= static_cast<size_t>(s.ColsSize(batch)),
             "Conv2d patch gradient scratch size");
  if (batch == 0) return;
  const int64_t pixels = static_cast<int64_t>(batch) * out.height * out.width;
  const int k = s.PatchSize();
  const ConstMapMat<T> grad_out(dy.data(), s.out_channels, pixels);
  const ConstMapMat<T> weight(w.data(), s.out_channels, k);
  if (const int vecs = DirectWeightGradVecs<T>(s); vecs > 0) {
    DirectConvWeightGradDispatch<T>(vecs, s, batch, x.data(), dy.data(), dw.data(), db.data());
  } else {
    const T* patches = x.data();
    if (!s.PatchesAreInput()) {
      // A direct forward pass made no patch matrix; this GEMM needs one.
      if (DirectForwardVecs<T>(s) > 0) Im2Col(s, batch, x.data(), cols.data());
      patches = cols.data();
    }
    Gemm(MapMat<T>(dw.data(), s.out_channels, k), grad_out,
         ConstMapMat<T>(patches, k, pixels).transpose(), true);
    AddRowSums(dy.data(), s.out_channels, pixels, db.data());
  }
  if (dx.empty()) return;
  if (s.PatchesAreInput()) {
    Gemm(MapMat<T>(dx.data(), k, pixels), weight.transpose(), grad_out, true);
  } else {
    Gemm(MapMat<T>(dcols.data(), k, pixels), weight.transpose(), grad_out, false);
    Col2ImAdd(s, batch, dcols.data(), dx.data());
  }
}

namespace {

// Calls visit(out_offset, window_corner_offset) for every output pixel of a max-pool.
template <typename Visit>
inline void ForEachWindow(const MaxPool2dShape& s, int batch, Visit visit) {
  const ImageShape out = s.Out();
  const int c = s.in.channels;
  const int64_t image_size = s.in.Size();
  int64_t o = 0;
  for (int n = 0; n < batch; ++n) {
    for (int oh = 0; oh < out.height; ++oh) {
      for (int ow = 0; ow < out.width; ++ow, o += c) {
        visit(o, n * image_size + (static_cast<int64_t>(oh) * s.stride * s.in.width +
                                   static_cast<int64_t>(ow) * s.stride) *
                                      c);
      }
    }
  }
}

// Offsets of the window cells from the window's corner, in row-major order.
inline int WindowOffsets(const MaxPool2dShape& s, int64_t* cell) {
  int count = 0;
  for (int ki = 0; ki < s.kernel; ++ki) {
    for (int kj = 0; kj < s.kernel; ++kj) {
      cell[count++] = (static_cast<int64_t>(ki) * s.in.width + kj) * s.in.channels;
    }
  }
  return count;
}

constexpr int kMaxPoolWindow = 64;  // cells per window (8x8)

}  // namespace

template <typename T>
void MaxPool2dForward(const MaxPool2dShape& s, int batch, std::span<const T> x, std::span<T> y) {
  const ImageShape out = s.Out();
  MIRA_CHECK(out.height > 0 && out.width > 0, "MaxPool2d output is empty");
  MIRA_CHECK(s.kernel * s.kernel <= kMaxPoolWindow, "MaxPool2d window too large");
  MIRA_CHECK(x.size() == static_cast<size_t>(batch) * s.in.Size(), "MaxPool2d input size");
  MIRA_CHECK(y.size() == static_cast<size_t>(batch) * out.Size(), "MaxPool2d output size");
  using V = typename Simd<T>::V;
  constexpr int kLanes = Simd<T>::kLanes;
  const int c = s.in.channels;
  int64_t cell[kMaxPoolWindow];
  const int cells = WindowOffsets(s, cell);
  const T* in = x.data();
  T* res = y.data();
  if (c % kLanes == 0) {
    ForEachWindow(s, batch, [&](int64_t o, int64_t at) {
      for (int v = 0; v < c; v += kLanes) {
        V m = *reinterpret_cast<const V*>(in + at + v);
        for (int k = 1; k < cells; ++k) {
          const V a = *reinterpret_cast<const V*>(in + at + cell[k] + v);
          m = a > m ? a : m;
        }
        *reinterpret_cast<V*>(res + o + v) = m;
      }
    });
  } else {
    ForEachWindow(s, batch, [&](int64_t o, int64_t at) {
      for (int ch = 0; ch < c; ++ch) {
        T m = in[at + ch];
        for (int k = 1; k < cells; ++k) m = std::max(m, in[at + cell[k] + ch]);
        res[o + ch] = m;
      }
    });
  }
}

namespace {

template <typename T, bool kAssign>
void MaxPool2dBackwardImpl(const MaxPool2dShape& s, int batch, std::span<const T> x,
                           std::span<const T> y, std::span<const T> dy, std::span<T> dx) {
  MIRA_CHECK(s.kernel * s.kernel <= kMaxPoolWindow, "MaxPool2d window too large");
  MIRA_CHECK(x.size() == static_cast<size_t>(batch) * s.in.Size(), "MaxPool2d input size");
  MIRA_CHECK(y.size() == static_cast<size_t>(batch) * s.Out().Size(), "MaxPool2d output size");
  MIRA_CHECK(dy.size() == y.size(), "MaxPool2d output gradient size");
  MIRA_CHECK(dx.size() == x.size(), "MaxPool2d input gradient size");
  using V = typename Simd<T>::V;
  using Mask = decltype(V{} == V{});
  constexpr int kLanes = Simd<T>::kLanes;
  const int c = s.in.channels;
  int64_t cell[kMaxPoolWindow];
  const int cells = WindowOffsets(s, cell);
  const T* in = x.data();
  const T* out = y.data();
  const T* g = dy.data();
  T* d = dx.data();
  // Assigning only covers every input when the windows tile the image exactly; otherwise
  // clear first and add.
  const bool tiles =
      s.stride == s.kernel && s.in.height % s.kernel == 0 && s.in.width % s.kernel == 0;
  const bool assign = kAssign && tiles;
  if (kAssign && !tiles) std::fill(dx.begin(), dx.end(), T(0));
  if (c % kLanes == 0) {
    ForEachWindow(s, batch, [&](int64_t o, int64_t at) {
      for (int v = 0; v < c; v += kLanes) {
        const V m = *reinterpret_cast<const V*>(out + o + v);
        const V gv = *reinterpret_cast<const V*>(g + o + v);
        Mask taken = Mask{};
        for (int k = 0; k < cells; ++k) {
          const V a = *reinterpret_cast<const V*>(in + at + cell[k] + v);
          const Mask first = (a == m) & ~taken;
          taken |= first;
          V* dst = reinterpret_cast<V*>(d + at + cell[k] + v);
          if (assign) {
            *dst = first ? gv : V{};
          } else {
            *dst += first ? gv : V{};
          }
        }
      }
    });
  } else {
    ForEachWindow(s, batch, [&](int64_t o, int64_t at) {
      for (int ch = 0; ch < c; ++ch) {
        bool taken = false;
        for (int k = 0; k < cells; ++k) {
          const bool first = !taken && in[at + cell[k] + ch] == out[o + ch];
          taken |= first;
          const T add = first ? g[o + ch] : T(0);
          if (assign) {
            d[at + cell[k] + ch] = add;
          } else {
            d[at + cell[k] + ch] += add;
          }
        }
      }
    });
  }
}

}  // namespace

template <typename T>
void MaxPool2dBackward(const MaxPool2dShape& s, int batch, std::span<const T> x,
                       std::span<const T> y, std::span<const T> dy, std::span<T> dx) {
  MaxPool2dBackwardImpl<T, false>(s, batch, x, y, dy, dx);
}

template <typename T>
void MaxPool2dBackwardAssign(const MaxPool2dShape& s, int batch, std::span<const T> x,
                             std::span<const T> y, std::span<const T> dy, std::span<T> dx) {
  MaxPool2dBackwardImpl<T, true>(s, batch, x, y, dy, dx);
}

template <typename T>
void Relu(std::span<T> x) {
  MapArr<T> a(x.data(), static_cast<Eigen::Index>(x.size()));
  a = a.max(T(0));
}

template <typename T>
void ReluBackward(std::span<const T> y, std::span<T> dy) {
  MIRA_CHECK(y.size() == dy.size(), "ReLU gradient size");
  const Eigen::Index n = static_cast<Eigen::Index>(y.size());
  MapArr<T> g(dy.data(), n);
  g = (ConstMapArr<T>(y.data(), n) > T(0)).select(g, T(0));
}

template <typename T>
void Tanh(std::span<T> x) {
  MapArr<T> a(x.data(), static_cast<Eigen::Index>(x.size()));
  a = a.tanh();
}

template <typename T>
void TanhBackward(std::span<const T> y, std::span<T> dy) {
  MIRA_CHECK(y.size() == dy.size(), "tanh gradient size");
  const Eigen::Index n = static_cast<Eigen::Index>(y.size());
  const ConstMapArr<T> out(y.data(), n);
  MapArr<T> g(dy.data(), n);
  g *= T(1) - out.square();
}

template <typename T>
void ConcatForward(int batch, int size_a, int size_b, std::span<const T> a, std::span<const T> b,
                   std::span<T> y) {
  MIRA_CHECK(a.size() == static_cast<size_t>(batch) * size_a, "Concat first input size");
  MIRA_CHECK(b.size() == static_cast<size_t>(batch) * size_b, "Concat second input size");
  MIRA_CHECK(y.size() == a.size() + b.size(), "Concat output size");
  const int size_y = size_a + size_b;
  for (int n = 0; n < batch; ++n) {
    std::copy_n(a.data() + static_cast<int64_t>(n) * size_a, size_a,
                y.data() + static_cast<int64_t>(n) * size_y);
    std::copy_n(b.data() + static_cast<int64_t>(n) * size_b, size_b,
                y.data() + static_cast<int64_t>(n) * size_y + size_a);
  }
}

template <typename T>
void ConcatBackward(int batch, int size_a, int size_b, std::span<const T> dy, std::span<T> da,
                    std::span<T> db) {
  const int size_y = size_a + size_b;
  MIRA_CHECK(dy.size() == static_cast<size_t>(batch) * size_y, "Concat output gradient size");
  MIRA_CHECK(da.empty() || da.size() == static_cast<size_t>(batch) * size_a, "Concat da size");
  MIRA_CHECK(db.empty() || db.size() == static_cast<size_t>(batch) * size_b, "Concat db size");
  for (int n = 0; n < batch; ++n) {
    const T* g = dy.data() + static_cast<int64_t>(n) * size_y;
    if (!da.empty()) {
      T* out = da.data() + static_cast<int64_t>(n) * size_a;
      for (int j = 0; j < size_a; ++j) out[j] += g[j];
    }
    if (!db.empty()) {
      T* out = db.data() + static_cast<int64_t>(n) * size_b;
      for (int j = 0; j < size_b; ++j) out[j] += g[size_a + j];
    }
  }
}

template <typename T>
void OneHot(std::span<const int> indices, int depth, std::span<T> y) {
  MIRA_CHECK(y.size() == indices.size() * depth, "one-hot output size");
  std::fill(y.begin(), y.end(), T(0));
  for (size_t n = 0; n < indices.size(); ++n) {
    MIRA_CHECK(indices[n] >= 0 && indices[n] < depth, "one-hot index out of range");
    y[n * depth + indices[n]] = T(1);
  }
}

template <typename T>
void BytesToScalars(std::span<const uint8_t> bytes, T scale, std::span<T> y) {
  MIRA_CHECK(y.size() == bytes.size(), "byte conversion size");
  // Restrict: bytes may alias anything, which would otherwise keep this loop scalar.
  const uint8_t* __restrict in = bytes.data();
  T* __restrict out = y.data();
  for (size_t i = 0; i < bytes.size(); ++i) out[i] = scale * static_cast<T>(in[i]);
}

namespace {

// TilesToScalars for tile rows of kRowLen values (0: any length, given as row_len). A fixed
// length lets the compiler turn each row into a few vector conversions; with a run-time
// length the loop stays scalar and the conversion costs a fifth of RGB training.
template <typename T, int kRowLen>
void TilesToScalarsRows(const ImageShape& image, int tile, int batch, const uint8_t* __restrict in,
                        T scale, T* __restrict out) {
  const int row_len = kRowLen > 0 ? kRowLen : tile * image.channels;
  const int64_t image_row = static_cast<int64_t>(image.width) * image.channels;
  for (int n = 0; n < batch; ++n) {
    const uint8_t* src_image = in + static_cast<int64_t>(n) * image.Size();
    for (int th = 0; th < image.height / tile; ++th) {
      for (int tw = 0; tw < image.width / tile; ++tw) {
        const uint8_t* corner = src_image + th * tile * image_row + tw * row_len;
        for (int ki = 0; ki < tile; ++ki) {
          const uint8_t* __restrict src = corner + ki * image_row;
          for (int j = 0; j < row_len; ++j) out[j] = scale * static_cast<T>(src[j]);
          out += row_len;
        }
      }
    }
  }
}

}  // namespace

template <typename T>
void TilesToScalars(const ImageShape& image, int tile, int batch, std::span<const uint8_t> bytes,
                    T scale, std::span<T> y) {
  MIRA_CHECK(tile > 0 && image.height % tile == 0 && image.width % tile == 0,
             "image sides must be multiples of the tile");
  MIRA_CHECK(bytes.size() == static_cast<size_t>(batch) * image.Size(),
             "tile conversion input size");
  MIRA_CHECK(y.size() == bytes.size(), "tile conversion output size");
  if (tile * image.channels == 24) {  // the RGB view's 8-pixel tiles of 3 channels
    TilesToScalarsRows<T, 24>(image, tile, batch, bytes.data(), scale, y.data());
  } else {
    TilesToScalarsRows<T, 0>(image, tile, batch, bytes.data(), scale, y.data());
  }
}

#define MIRA_NN_INSTANTIATE_LAYERS(T)                                                              \
  template void LinearForward<T>(const LinearShape&, int, std::span<const T>, std::span<const T>,  \
                                 std::span<const T>, std::span<T>);                                \
  template void LinearBackward<T>(const LinearShape&, int, std::span<const T>, std::span<const T>, \
                                  std::span<const T>, std::span<T>, std::span<T>, std::span<T>);   \
  template void Conv2dForward<T>(const Conv2dShape&, int, std::span<const T>, std::span<const T>,  \
                                 std::span<const T>, std::span<T>, std::span<T>);                  \
  template void Conv2dReluForward<T>(const Conv2dShape&, int, std::span<const T>,                  \
                                     std::span<const T>, std::span<const T>, std::span<T>,         \
                                     std::span<T>);                                                \
  template void Conv2dBackward<T>(const Conv2dShape&, int, std::span<const T>, std::span<T>,       \
                                  std::span<const T>, std::span<const T>, std::span<T>,            \
                                  std::span<T>, std::span<T>, std::span<T>);                       \
  template void MaxPool2dForward<T>(const MaxPool2dShape&, int, std::span<const T>, std::span<T>); \
  template void MaxPool2dBackward<T>(const MaxPool2dShape&, int, std::span<const T>,               \
                                     std::span<const T>, std::span<const T>, std::span<T>);        \
  template void MaxPool2dBackwardAssign<T>(const MaxPool2dShape&, int, std::span<const T>,         \
                                           std::span<const T>, std::span<const T>, std::span<T>);  \
  template void Relu<T>(std::span<T>);                                                             \
  template void ReluBackward<T>(std::span<const T>, std::span<T>);                                 \
  template void Tanh<T>(std::span<T>);                                                             \
  template void TanhBackward<T>(std::span<const T>, std::span<T>);                                 \
  template void ConcatForward<T>(int, int, int, std::span<const T>, std::span<const T>,            \
                                 std::span<T>);                                                    \
  template void ConcatBackward<T>(int, int, int, std::span<const T>, std::span<T>, std::span<T>);  \
  template void OneHot<T>(std::span<const int>, int, std::span<T>);                                \
  template void BytesToScalars<T>(std::span<const uint8_t>, T, std::span<T>);                      \
  template void TilesToScalars<T>(const ImageShape&, int, int, std::span<const uint8_t>, T,        \
                                  std::span<T>);

MIRA_NN_INSTANTIATE_LAYERS(float)
MIRA_NN_INSTANTIATE_LAYERS(double)

}  // namespace mira::nn
