// The network's building blocks: forward and hand-written backward passes on flat buffers.
//
// Layout conventions (every function here follows them):
// - A batch is sample-major: sample n's values are x[n * size, (n + 1) * size).
// - An image is HWC, channels fastest, exactly like the observation bytes (symbolic
//   image[x][y][c] is read as height = x, width = y). Flattening an image is therefore the
//   identity on memory: a conv output feeds a Linear layer without a copy.
// - Weights are stored input-major, TensorFlow's layout: a Linear weight is w[i * out + o] (the
//   column-major out x in matrix W of y = W x), a Conv2d weight is HWIO,
//   w[((kh * kernel + kw) * in_channels + c) * out_channels + o]. The inner dimension is the
//   output channel, so the SIMD kernels load a weight row for all outputs at once and never
//   transpose.
// - Backward functions ADD their gradients into dw, db and dx (the caller zeroes them), so
//   gradients from several consumers of one tensor simply accumulate. An empty dx skips the
//   input gradient (the network's first layer does not need it). The exceptions say so:
//   activations turn dL/dy into dL/dx in place, MaxPool2dBackwardAssign sets dx.
//
// Speed: convolutions without padding whose out_channels is a multiple of the SIMD width (16
// floats / 8 doubles) use direct kernels; everything else is im2col + Eigen GEMM, split so that
// Eigen never allocates. Rounding is a function of the shapes and of the output buffers'
// addresses modulo 64 (Eigen computes an unaligned head of an elementwise pass or of a small
// product with scalar code), never of the inputs' addresses; the network keeps every output in
// its own 64-byte-aligned workspace, so its results do not depend on any caller's memory.
//
// Every function is a template on the scalar (float for training, double for finite-difference
// checks), explicitly instantiated for both in layers.cpp; Eigen stays inside that file.
#pragma once

#include <cstdint>
#include <span>

namespace mira::nn {

// Height x width x channels of one image in a batch.
struct ImageShape {
  int height = 0;
  int width = 0;
  int channels = 0;

  // Values in one image.
  int Size() const { return height * width * channels; }
  bool operator==(const ImageShape&) const = default;
};

// A 2-D convolution with a square kernel, one stride and symmetric zero padding.
struct Conv2dShape {
  ImageShape in;
  int out_channels = 0;
  int kernel = 1;
  int stride = 1;
  int padding = 0;

  // The output image (floor division, as PyTorch).
  ImageShape Out() const;
  // Values in one patch: kernel * kernel * in.channels (the inner dimension of the GEMM).
  int PatchSize() const { return kernel * kernel * in.channels; }
  // Values in the weight matrix.
  int WeightSize() const { return out_channels * PatchSize(); }
  // True when the patch matrix is the input itself (1x1 stride-1 kernels, or a kernel covering
  // the whole unpadded input), so no im2col copy is made.
  bool PatchesAreInput() const;
  // Scratch values Conv2dForward needs for the patch matrix of `batch` images (0 when
  // PatchesAreInput()); Conv2dBackward needs the same amount for its patch gradients.
  int64_t ColsSize(int batch) const;
};

// A fully connected layer.
struct LinearShape {
  int in = 0;
  int out = 0;
};

// Max pooling over square windows (overlapping when stride < kernel), no padding, floor mode as
// PyTorch.
struct MaxPool2dShape {
  ImageShape in;
  int kernel = 2;
  int stride = 2;

  // The output image.
  ImageShape Out() const;
};

// y = W x + b for `batch` samples: y[n * out + o] = b[o] + sum_i w[i * out + o] x[n * in + i].
template <typename T>
void LinearForward(const LinearShape& s, int batch, std::span<const T> x, std::span<const T> w,
                   std::span<const T> b, std::span<T> y);

// Adds dL/dw, dL/db and (unless dx is empty) dL/dx given dL/dy and the forward input x.
template <typename T>
void LinearBackward(const LinearShape& s, int batch, std::span<const T> x, std::span<const T> w,
                    std::span<const T> dy, std::span<T> dw, std::span<T> db, std::span<T> dx);

// Convolution; y is batch x Out() in HWC. Without padding, and with out_channels a multiple of
// the SIMD width, a direct kernel reads patches straight from x; otherwise im2col into `cols`
// (ColsSize(batch) values of scratch, kept for the backward pass) and one GEMM.
template <typename T>
void Conv2dForward(const Conv2dShape& s, int batch, std::span<const T> x, std::span<const T> w,
                   std::span<const T> b, std::span<T> cols, std::span<T> y);

// Conv2dForward followed by Relu on y, fused into the direct kernel's stores when it applies.
template <typename T>
void Conv2dReluForward(const Conv2dShape& s, int batch, std::span<const T> x, std::span<const T> w,
                       std::span<const T> b, std::span<T> cols, std::span<T> y);

// Adds dL/dw, dL/db and (unless dx is empty) dL/dx. `x` is the forward's input and `cols` the
// scratch it was given (the backward pass rebuilds the patch matrix there when the forward's
// direct kernel made none); `dcols` is ColsSize(batch) values of scratch.
template <typename T>
void Conv2dBackward(const Conv2dShape& s, int batch, std::span<const T> x, std::span<T> cols,
                    std::span<const T> w, std::span<const T> dy, std::span<T> dw, std::span<T> db,
                    std::span<T> dcols, std::span<T> dx);

// Max pooling.
template <typename T>
void MaxPool2dForward(const MaxPool2dShape& s, int batch, std::span<const T> x, std::span<T> y);

// Adds dL/dx: each output's gradient goes to the first input of its window (row-major order)
// that equals the output, i.e. the maximum. x and y are the forward's input and output;
// finding the winner again costs less than storing it, and vectorises.
template <typename T>
void MaxPool2dBackward(const MaxPool2dShape& s, int batch, std::span<const T> x,
                       std::span<const T> y, std::span<const T> dy, std::span<T> dx);

// As MaxPool2dBackward but sets dx instead of adding to it (inputs no window chose get 0),
// which spares the caller zeroing a buffer four times the output's size.
template <typename T>
void MaxPool2dBackwardAssign(const MaxPool2dShape& s, int batch, std::span<const T> x,
                             std::span<const T> y, std::span<const T> dy, std::span<T> dx);

// y = max(x, 0) in place.
template <typename T>
void Relu(std::span<T> x);

// dy *= (y > 0): dL/dy becomes dL/dx in place, from the forward's output y.
template <typename T>
void ReluBackward(std::span<const T> y, std::span<T> dy);

// y = tanh(x) in place.
template <typename T>
void Tanh(std::span<T> x);

// dy *= 1 - y^2: dL/dy becomes dL/dx in place, from the forward's output y.
template <typename T>
void TanhBackward(std::span<const T> y, std::span<T> dy);

// Per sample, y = [a, b]: a has size_a values per sample, b size_b.
template <typename T>
void ConcatForward(int batch, int size_a, int size_b, std::span<const T> a, std::span<const T> b,
                   std::span<T> y);

// Adds the two halves of dL/dy into da and db (either may be empty to skip it).
template <typename T>
void ConcatBackward(int batch, int size_a, int size_b, std::span<const T> dy, std::span<T> da,
                    std::span<T> db);

// y[n * depth + indices[n]] = 1, zeros elsewhere. Indices must lie in [0, depth). The input is
// discrete, so there is no backward pass.
template <typename T>
void OneHot(std::span<const int> indices, int depth, std::span<T> y);

// y = scale * bytes (observations enter the network this way). No backward pass.
template <typename T>
void BytesToScalars(std::span<const uint8_t> bytes, T scale, std::span<T> y);

// y = scale * bytes of `batch` HWC images of `image` (height and width multiples of `tile`),
// rearranged tile by tile ("space to depth"): the tile at (th, tw) becomes pixel (th, tw) of a
// (height / tile) x (width / tile) image whose tile * tile * channels channels are the tile's
// values in kernel-row, kernel-column, channel order. That is exactly the patch matrix im2col
// makes for a tile x tile convolution of stride tile, so that convolution becomes a 1x1
// convolution of the rearranged image, which needs no im2col copy. No backward pass.
template <typename T>
void TilesToScalars(const ImageShape& image, int tile, int batch, std::span<const uint8_t> bytes,
                    T scale, std::span<T> y);

}  // namespace mira::nn
