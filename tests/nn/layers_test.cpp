// Each layer's forward against a plain loop and its backward against central finite differences
// (double precision), including that backward passes add into their gradient buffers.
#include "mira/nn/layers.h"

#include <fmt/format.h>

#include <catch2/catch.hpp>
#include <vector>

#include "mira/core/check.h"
#include "nn/grad_check.h"

namespace {

using mira::core::Rng;
using mira::nn::Conv2dShape;
using mira::nn::ImageShape;
using mira::nn::LinearShape;
using mira::nn::MaxPool2dShape;
using mira::nn::testing::AwayFromZero;
using mira::nn::testing::Dot;
using mira::nn::testing::MaxRelativeError;
using mira::nn::testing::NumericGradient;
using mira::nn::testing::Uniform;

constexpr double kTolerance = 1e-6;

// Backward results minus what was in the buffers before: checks "adds" and the value at once.
std::vector<double> Added(const std::vector<double>& after, const std::vector<double>& before) {
  std::vector<double> d(after.size());
  for (size_t i = 0; i < after.size(); ++i) d[i] = after[i] - before[i];
  return d;
}

// A direct convolution, straight from the definition.
std::vector<double> NaiveConv(const Conv2dShape& s, int batch, const std::vector<double>& x,
                              const std::vector<double>& w, const std::vector<double>& b) {
  const ImageShape out = s.Out();
  std::vector<double> y(static_cast<size_t>(batch) * out.Size());
  for (int n = 0; n < batch; ++n) {
    for (int oh = 0; oh < out.height; ++oh) {
      for (int ow = 0; ow < out.width; ++ow) {
        for (int o = 0; o < s.out_channels; ++o) {
          double sum = b[o];
          for (int ki = 0; ki < s.kernel; ++ki) {
            for (int kj = 0; kj < s.kernel; ++kj) {
              const int ih = oh * s.stride - s.padding + ki;
              const int iw = ow * s.stride - s.padding + kj;
              if (ih < 0 || iw < 0 || ih >= s.in.height || iw >= s.in.width) continue;
              for (int c = 0; c < s.in.channels; ++c) {
                sum += w[((ki * s.kernel + kj) * s.in.channels + c) * s.out_channels + o] *
                       x[((static_cast<size_t>(n) * s.in.height + ih) * s.in.width + iw) *
                             s.in.channels +
                         c];
              }
            }
          }
          y[((static_cast<size_t>(n) * out.height + oh) * out.width + ow) * out.channels + o] = sum;
        }
      }
    }
  }
  return y;
}

TEST_CASE("Linear forward is W x + b and its backward matches finite differences", "[nn]") {
  // 16 outputs (a multiple of the SIMD width) take the direct kernel, 4 the GEMM.
  for (const LinearShape s : {LinearShape{5, 4}, LinearShape{7, 16}}) {
    SECTION(fmt::format("{} -> {}", s.in, s.out)) {
      Rng rng(1);
      const int batch = 3;
      std::vector<double> x = Uniform(batch * s.in, -1, 1, rng);
      std::vector<double> w = Uniform(s.in * s.out, -1, 1, rng);
      std::vector<double> b = Uniform(s.out, -1, 1, rng);
      const std::vector<double> dy = Uniform(batch * s.out, -1, 1, rng);
      std::vector<double> y(batch * s.out);
      auto loss = [&] {
        mira::nn::LinearForward<double>(s, batch, x, w, b, y);
        return Dot(dy, y);
      };
      loss();
      for (int n = 0; n < batch; ++n) {
        for (int o = 0; o < s.out; ++o) {
          double ref = b[o];
          for (int i = 0; i < s.in; ++i) ref += w[i * s.out + o] * x[n * s.in + i];
          CHECK(y[n * s.out + o] == Approx(ref).epsilon(1e-12));
        }
      }
      const std::vector<double> dw0 = Uniform(w.size(), -1, 1, rng);
      const std::vector<double> db0 = Uniform(b.size(), -1, 1, rng);
      const std::vector<double> dx0 = Uniform(x.size(), -1, 1, rng);
      std::vector<double> dw = dw0, db = db0, dx = dx0;
      mira::nn::LinearBackward<double>(s, batch, x, w, dy, dw, db, dx);
      CHECK(MaxRelativeError(Added(dw, dw0), NumericGradient(w, loss)) < kTolerance);
      CHECK(MaxRelativeError(Added(db, db0), NumericGradient(b, loss)) < kTolerance);
      CHECK(MaxRelativeError(Added(dx, dx0), NumericGradient(x, loss)) < kTolerance);
    }
  }
}

TEST_CASE("Products large enough to be split (so Eigen never allocates) equal plain loops",
          "[nn]") {
  // 7 outputs take the GEMM path; 3000 samples split its columns (forward, dx) and its depth
  // (dw) into many pieces.
  const LinearShape s{64, 7};
  const int batch = 3000;
  Rng rng(7);
  const std::vector<double> x = Uniform(batch * s.in, -1, 1, rng);
  const std::vector<double> w = Uniform(s.in * s.out, -1, 1, rng);
  const std::vector<double> b = Uniform(s.out, -1, 1, rng);
  const std::vector<double> dy = Uniform(batch * s.out, -1, 1, rng);
  std::vector<double> y(batch * s.out), dw(w.size()), db(b.size()), dx(x.size());
  mira::nn::LinearForward<double>(s, batch, x, w, b, y);
  mira::nn::LinearBackward<double>(s, batch, x, w, dy, dw, db, dx);
  std::vector<double> ref_dw(w.size()), ref_db(b.size());
  double worst = 0;
  for (int n = 0; n < batch; ++n) {
    for (int o = 0; o < s.out; ++o) {
      double ref = b[o];
      for (int i = 0; i < s.in; ++i) {
        ref += w[i * s.out + o] * x[n * s.in + i];
        ref_dw[i * s.out + o] += dy[n * s.out + o] * x[n * s.in + i];
      }
      ref_db[o] += dy[n * s.out + o];
      worst = std::max(worst, std::abs(y[n * s.out + o] - ref));
    }
    for (int i = 0; i < s.in; ++i) {
      double ref = 0;
      for (int o = 0; o < s.out; ++o) ref += w[i * s.out + o] * dy[n * s.out + o];
      worst = std::max(worst, std::abs(dx[n * s.in + i] - ref));
    }
  }
  for (size_t i = 0; i < dw.size(); ++i) worst = std::max(worst, std::abs(dw[i] - ref_dw[i]));
  for (size_t i = 0; i < db.size(); ++i) worst = std::max(worst, std::abs(db[i] - ref_db[i]));
  CHECK(worst < 1e-10);
}

TEST_CASE("Conv2d forward equals a direct convolution and backward matches finite differences",
          "[nn]") {
  struct Case {
    const char* what;
    Conv2dShape shape;
  };
  const Case cases[] = {
      {"2x2 stride 1 (the symbolic stack)", {{7, 7, 3}, 4, 2, 1, 0}},
      {"3x3 stride 2 padding 1", {{6, 5, 2}, 3, 3, 2, 1}},
      {"8x8 stride 8 (RGB tiles)", {{16, 16, 3}, 2, 8, 8, 0}},
      {"kernel covering the input (no im2col copy)", {{2, 2, 3}, 4, 2, 1, 0}},
      {"1x1 (no im2col copy)", {{3, 2, 3}, 2, 1, 1, 0}},
      {"padding wider than the kernel reach", {{3, 3, 1}, 2, 2, 1, 2}},
      // out_channels a multiple of the SIMD width: the direct kernels (forward and, for
      // patches up to 32 values, weight gradient).
      {"direct, 2x2x3 -> 16", {{5, 4, 3}, 16, 2, 1, 0}},
      {"direct, 2x2x16 -> 8, stride 2", {{5, 5, 16}, 8, 2, 2, 0}},
      {"direct, 8x8x3 -> 8, stride 8", {{16, 8, 3}, 8, 8, 8, 0}},
      {"direct, 2x2x2 -> 32", {{3, 3, 2}, 32, 2, 1, 0}},
      {"direct, 3x3x3 -> 8 (patch of 27)", {{5, 5, 3}, 8, 3, 1, 0}},
  };
  Rng rng(2);
  for (const Case& c : cases) {
    SECTION(c.what) {
      const Conv2dShape& s = c.shape;
      const int batch = 2;
      std::vector<double> x = Uniform(batch * s.in.Size(), -1, 1, rng);
      std::vector<double> w = Uniform(s.WeightSize(), -1, 1, rng);
      std::vector<double> b = Uniform(s.out_channels, -1, 1, rng);
      const std::vector<double> dy = Uniform(batch * s.Out().Size(), -1, 1, rng);
      std::vector<double> cols(s.ColsSize(batch)), dcols(s.ColsSize(batch));
      std::vector<double> y(batch * s.Out().Size());
      auto loss = [&] {
        mira::nn::Conv2dForward<double>(s, batch, x, w, b, cols, y);
        return Dot(dy, y);
      };
      loss();
      const std::vector<double> ref = NaiveConv(s, batch, x, w, b);
      REQUIRE(y.size() == ref.size());
      for (size_t i = 0; i < y.size(); ++i) CHECK(y[i] == Approx(ref[i]).margin(1e-12));

      const std::vector<double> dw0 = Uniform(w.size(), -1, 1, rng);
      const std::vector<double> db0 = Uniform(b.size(), -1, 1, rng);
      const std::vector<double> dx0 = Uniform(x.size(), -1, 1, rng);
      std::vector<double> dw = dw0, db = db0, dx = dx0;
      mira::nn::Conv2dBackward<double>(s, batch, x, cols, w, dy, dw, db, dcols, dx);
      CHECK(MaxRelativeError(Added(dw, dw0), NumericGradient(w, loss)) < kTolerance);
      CHECK(MaxRelativeError(Added(db, db0), NumericGradient(b, loss)) < kTolerance);
      CHECK(MaxRelativeError(Added(dx, dx0), NumericGradient(x, loss)) < kTolerance);

      // Without dx (the network's first layer) the parameter gradients are the same.
      loss();  // the finite differences left perturbed patches in cols
      // The fused ReLU variant equals Conv2dForward then Relu (into the same buffer: small
      // products may round an unaligned destination's head differently, see layers.h).
      std::vector<double> relu = y;
      mira::nn::Relu<double>(relu);
      mira::nn::Conv2dReluForward<double>(s, batch, x, w, b, cols, y);
      CHECK(y == relu);
      std::vector<double> dw2 = dw0, db2 = db0;
      mira::nn::Conv2dBackward<double>(s, batch, x, cols, w, dy, dw2, db2, {}, {});
      // Equal up to rounding: the two paths may order a product's sums differently.
      for (size_t i = 0; i < dw.size(); ++i) CHECK(dw2[i] == Approx(dw[i]).epsilon(1e-12));
      for (size_t i = 0; i < db.size(); ++i) CHECK(db2[i] == Approx(db[i]).epsilon(1e-12));
    }
  }
}

TEST_CASE("Float Conv2d kernels agree with double precision on the networks' shapes", "[nn]") {
  // A float vector holds twice the values of a double one (16 under AVX-512, 8 under AVX2),
  // so these take the direct kernels the double tests above reach with other channel counts,
  // with 1, 2 and 4 vectors of outputs on either target.
  const Conv2dShape shapes[] = {{{7, 7, 3}, 16, 2, 1, 0},  {{3, 3, 16}, 32, 2, 1, 0},
                                {{2, 2, 32}, 64, 2, 1, 0}, {{56, 56, 3}, 16, 8, 8, 0},
                                {{5, 5, 6}, 16, 2, 1, 0},  {{4, 4, 3}, 48, 2, 1, 0},
                                {{5, 5, 3}, 8, 2, 1, 0},   {{16, 8, 3}, 8, 8, 8, 0}};
  Rng rng(6);
  for (const Conv2dShape& s : shapes) {
    INFO(fmt::format("{}x{}x{} -> {}, kernel {} stride {}", s.in.height, s.in.width, s.in.channels,
                     s.out_channels, s.kernel, s.stride));
    const int batch = 3;
    const std::vector<double> x = Uniform(batch * s.in.Size(), -1, 1, rng);
    const std::vector<double> w = Uniform(s.WeightSize(), -1, 1, rng);
    const std::vector<double> b = Uniform(s.out_channels, -1, 1, rng);
    const std::vector<double> dy = Uniform(batch * s.Out().Size(), -1, 1, rng);
    const std::vector<double> y_ref = NaiveConv(s, batch, x, w, b);
    std::vector<double> dw(w.size()), db(b.size()), dx(x.size()), cols(s.ColsSize(batch)),
        dcols(cols.size()), y(y_ref.size());
    mira::nn::Conv2dForward<double>(s, batch, x, w, b, cols, y);
    mira::nn::Conv2dBackward<double>(s, batch, x, cols, w, dy, dw, db, dcols, dx);

    auto to_float = [](const std::vector<double>& v) {
      return std::vector<float>(v.begin(), v.end());
    };
    const std::vector<float> xf = to_float(x), wf = to_float(w), bf = to_float(b),
                             dyf = to_float(dy);
    std::vector<float> yf(y.size()), dwf(w.size()), dbf(b.size()), dxf(x.size()),
        colsf(cols.size()), dcolsf(cols.size());
    mira::nn::Conv2dForward<float>(s, batch, xf, wf, bf, colsf, yf);
    mira::nn::Conv2dBackward<float>(s, batch, xf, colsf, wf, dyf, dwf, dbf, dcolsf, dxf);
    auto close = [](const std::vector<float>& f, const std::vector<double>& d) {
      double scale = 0, worst = 0;
      for (size_t i = 0; i < d.size(); ++i) {
        scale = std::max(scale, std::abs(d[i]));
        worst = std::max(worst, std::abs(f[i] - d[i]));
      }
      return worst <= 1e-5 * scale;
    };
    CHECK(close(yf, y_ref));
    CHECK(close(dwf, dw));
    CHECK(close(dbf, db));
    CHECK(close(dxf, dx));
  }
}

TEST_CASE("Conv2d output sizes follow PyTorch's floor rule", "[nn]") {
  CHECK(Conv2dShape{{7, 7, 3}, 16, 2, 1, 0}.Out() == ImageShape{6, 6, 16});
  CHECK(Conv2dShape{{56, 56, 3}, 16, 8, 8, 0}.Out() == ImageShape{7, 7, 16});
  CHECK(Conv2dShape{{6, 5, 2}, 3, 3, 2, 1}.Out() == ImageShape{3, 3, 3});
  CHECK(Conv2dShape{{2, 2, 32}, 64, 2, 1, 0}.PatchesAreInput());
  CHECK_FALSE(Conv2dShape{{3, 3, 16}, 32, 2, 1, 0}.PatchesAreInput());
}

TEST_CASE("MaxPool2d takes window maxima (6x6 and 7x7 to 3x3) and routes gradients to them",
          "[nn]") {
  // 16 channels take the vector path, 3 the scalar one.
  for (const int side : {6, 7}) {
    for (const int channels : {3, 16}) {
      SECTION(fmt::format("input {0}x{0}x{1}", side, channels)) {
        const MaxPool2dShape s{{side, side, channels}, 2, 2};
        REQUIRE(s.Out() == ImageShape{3, 3, channels});
        const int batch = 2;
        Rng rng(3);
        // Distinct values 0.01 apart, shuffled: no ties within a finite-difference step.
        std::vector<double> x(batch * s.in.Size());
        for (size_t i = 0; i < x.size(); ++i) x[i] = 0.01 * static_cast<double>(i) - 1.0;
        for (size_t i = x.size() - 1; i > 0; --i) {
          std::swap(x[i], x[rng.UniformInt(0, static_cast<int64_t>(i) + 1)]);
        }
        const std::vector<double> dy = Uniform(batch * s.Out().Size(), -1, 1, rng);
        std::vector<double> y(dy.size());
        auto loss = [&] {
          mira::nn::MaxPool2dForward<double>(s, batch, x, y);
          return Dot(dy, y);
        };
        loss();
        for (int n = 0; n < batch; ++n) {
          for (int oh = 0; oh < 3; ++oh) {
            for (int ow = 0; ow < 3; ++ow) {
              for (int c = 0; c < channels; ++c) {
                double best = -1e9;
                for (int ki = 0; ki < 2; ++ki) {
                  for (int kj = 0; kj < 2; ++kj) {
                    best = std::max(
                        best, x[((n * side + 2 * oh + ki) * side + 2 * ow + kj) * channels + c]);
                  }
                }
                CHECK(y[((n * 3 + oh) * 3 + ow) * channels + c] == best);
              }
            }
          }
        }
        const std::vector<double> dx0 = Uniform(x.size(), -1, 1, rng);
        std::vector<double> dx = dx0;
        mira::nn::MaxPool2dBackward<double>(s, batch, x, y, dy, dx);
        const std::vector<double> numeric = NumericGradient(x, loss);
        CHECK(MaxRelativeError(Added(dx, dx0), numeric) < kTolerance);
        // The assigning variant overwrites stale values (7x7: the uncovered last row and column
        // get zeros).
        loss();  // y again from the unperturbed x
        std::vector<double> set = dx0;
        mira::nn::MaxPool2dBackwardAssign<double>(s, batch, x, y, dy, set);
        CHECK(MaxRelativeError(set, numeric) < kTolerance);
      }
    }
  }
}

TEST_CASE("MaxPool2d gives a tied maximum's gradient to the first window cell only", "[nn]") {
  // 16 channels take the vector path in float, 3 the scalar one.
  for (const int channels : {3, 16}) {
    const MaxPool2dShape s{{2, 2, channels}, 2, 2};
    std::vector<float> x(4 * channels, 1.0f);
    for (int ch = 0; ch < channels; ++ch) x[ch] = 0.5f;  // cells 1..3 tie at the maximum
    std::vector<float> y(channels), dy(channels, 2.0f), dx(x.size(), 0.0f);
    mira::nn::MaxPool2dForward<float>(s, 1, x, y);
    mira::nn::MaxPool2dBackward<float>(s, 1, x, y, dy, dx);
    for (int ch = 0; ch < channels; ++ch) {
      CHECK(y[ch] == 1.0f);
      CHECK(dx[ch] == 0.0f);
      CHECK(dx[channels + ch] == 2.0f);
      CHECK(dx[2 * channels + ch] == 0.0f);
      CHECK(dx[3 * channels + ch] == 0.0f);
    }
  }
}

TEST_CASE("ReLU and tanh backward passes match finite differences", "[nn]") {
  Rng rng(4);
  const std::vector<double> x0 = AwayFromZero(40, 0.05, 2.0, rng);
  const std::vector<double> dy = Uniform(x0.size(), -1, 1, rng);
  for (const bool relu : {true, false}) {
    SECTION(relu ? "ReLU" : "tanh") {
      std::vector<double> x = x0, y;
      auto loss = [&] {
        y = x;
        if (relu) {
          mira::nn::Relu<double>(y);
        } else {
          mira::nn::Tanh<double>(y);
        }
        return Dot(dy, y);
      };
      loss();
      for (size_t i = 0; i < x.size(); ++i) {
        CHECK(y[i] == Approx(relu ? std::max(x[i], 0.0) : std::tanh(x[i])).epsilon(1e-14));
      }
      std::vector<double> g = dy;
      if (relu) {
        mira::nn::ReluBackward<double>(y, g);
      } else {
        mira::nn::TanhBackward<double>(y, g);
      }
      CHECK(MaxRelativeError(g, NumericGradient(x, loss)) < kTolerance);
    }
  }
}

TEST_CASE("Concat lays samples out side by side and its backward splits and adds the gradient",
          "[nn]") {
  Rng rng(5);
  const int batch = 3, size_a = 4, size_b = 2;
  std::vector<double> a = Uniform(batch * size_a, -1, 1, rng);
  std::vector<double> b = Uniform(batch * size_b, -1, 1, rng);
  const std::vector<double> dy = Uniform(batch * (size_a + size_b), -1, 1, rng);
  std::vector<double> y(dy.size());
  auto loss = [&] {
    mira::nn::ConcatForward<double>(batch, size_a, size_b, a, b, y);
    return Dot(dy, y);
  };
  loss();
  CHECK(y[6] == a[4]);  // sample 1 starts with its a
  CHECK(y[10] == b[2]);
  const std::vector<double> da0 = Uniform(a.size(), -1, 1, rng);
  const std::vector<double> db0 = Uniform(b.size(), -1, 1, rng);
  std::vector<double> da = da0, db = db0;
  mira::nn::ConcatBackward<double>(batch, size_a, size_b, dy, da, db);
  CHECK(MaxRelativeError(Added(da, da0), NumericGradient(a, loss)) < kTolerance);
  CHECK(MaxRelativeError(Added(db, db0), NumericGradient(b, loss)) < kTolerance);
}

TEST_CASE("A tile convolution of tiles rearranged by TilesToScalars is the same 1x1 convolution",
          "[nn]") {
  // The RGB encoder's first layer (8x8 tiles, stride 8) runs as a 1x1 convolution of the view
  // rearranged tile by tile: outputs and weight gradients must equal the tile convolution's
  // bit for bit, in float and in double, for the 56x56x3 view and an odd shape.
  Rng rng(17);
  const auto check = [&]<typename T>(T, const ImageShape& image, int tile, int out, int batch) {
    INFO(image.height << "x" << image.width << "x" << image.channels << " tile " << tile);
    std::vector<uint8_t> bytes(static_cast<size_t>(batch) * image.Size());
    for (uint8_t& b : bytes) b = static_cast<uint8_t>(rng.NextU64() & 0xff);
    const Conv2dShape as_tiles{image, out, tile, tile, 0};
    const Conv2dShape as_1x1{
        {image.height / tile, image.width / tile, tile * tile * image.channels}, out, 1, 1, 0};
    REQUIRE(as_1x1.Out() == as_tiles.Out());
    REQUIRE(as_1x1.PatchSize() == as_tiles.PatchSize());
    const T scale = T(1) / T(255);
    std::vector<T> hwc(bytes.size()), tiles(bytes.size());
    mira::nn::BytesToScalars<T>(bytes, scale, hwc);
    mira::nn::TilesToScalars<T>(image, tile, batch, bytes, scale, tiles);
    // A pixel of a tile lands where im2col puts it: (tile row, tile column, channel) order.
    const int tiles_w = image.width / tile;
    for (int probe = 0; probe < 50; ++probe) {
      const int n = static_cast<int>(rng.NextU64() % batch);
      const int h = static_cast<int>(rng.NextU64() % image.height);
      const int w = static_cast<int>(rng.NextU64() % image.width);
      const int c = static_cast<int>(rng.NextU64() % image.channels);
      const size_t from =
          ((static_cast<size_t>(n) * image.height + h) * image.width + w) * image.channels + c;
      const size_t to = (static_cast<size_t>(n) * (image.height / tile) * tiles_w +
                         (h / tile) * tiles_w + w / tile) *
                            as_1x1.in.channels +
                        ((h % tile) * tile + w % tile) * image.channels + c;
      CHECK(tiles[to] == hwc[from]);
    }
    std::vector<T> w(static_cast<size_t>(as_tiles.WeightSize())), b(static_cast<size_t>(out));
    for (T& v : w) v = static_cast<T>(rng.UniformDouble() - 0.5);
    for (T& v : b) v = static_cast<T>(rng.UniformDouble() - 0.5);
    const size_t y_size = static_cast<size_t>(batch) * as_tiles.Out().Size();
    std::vector<T> y_tiles(y_size), y_1x1(y_size);
    std::vector<T> cols(static_cast<size_t>(as_tiles.ColsSize(batch)));
    mira::nn::Conv2dReluForward<T>(as_tiles, batch, hwc, w, b, cols, y_tiles);
    mira::nn::Conv2dReluForward<T>(as_1x1, batch, tiles, w, b, {}, y_1x1);
    CHECK(y_1x1 == y_tiles);
    std::vector<T> dy(y_size);
    for (T& v : dy) v = static_cast<T>(rng.UniformDouble() - 0.5);
    std::vector<T> dw_tiles(w.size()), db_tiles(b.size()), dw_1x1(w.size()), db_1x1(b.size());
    mira::nn::Conv2dBackward<T>(as_tiles, batch, hwc, cols, w, dy, dw_tiles, db_tiles, {}, {});
    mira::nn::Conv2dBackward<T>(as_1x1, batch, tiles, {}, w, dy, dw_1x1, db_1x1, {}, {});
    CHECK(dw_1x1 == dw_tiles);
    CHECK(db_1x1 == db_tiles);
  };
  check(float{}, ImageShape{56, 56, 3}, 8, 16, 5);
  check(double{}, ImageShape{56, 56, 3}, 8, 16, 3);
  check(float{}, ImageShape{12, 8, 2}, 4, 5, 4);
  std::vector<uint8_t> bytes(10 * 10 * 3);
  std::vector<float> y(bytes.size());
  CHECK_THROWS_AS(mira::nn::TilesToScalars<float>({10, 10, 3}, 4, 1, bytes, 1.0f, y),
                  mira::core::InternalError);
}

TEST_CASE("OneHot sets exactly one 1 per sample and rejects out-of-range indices", "[nn]") {
  const std::vector<int> dirs = {0, 3, 1};
  std::vector<float> y(12, 7.0f);
  mira::nn::OneHot<float>(dirs, 4, y);
  const std::vector<float> expected = {1, 0, 0, 0, 0, 0, 0, 1, 0, 1, 0, 0};
  CHECK(y == expected);
  const std::vector<int> bad = {4};
  std::vector<float> z(4);
  CHECK_THROWS_AS(mira::nn::OneHot<float>(bad, 4, z), mira::core::InternalError);
}

TEST_CASE("Layers refuse buffers of the wrong size", "[nn]") {
  const LinearShape s{3, 2};
  std::vector<float> x(3), w(6), b(2), y(3);
  CHECK_THROWS_AS(mira::nn::LinearForward<float>(s, 1, x, w, b, y), mira::core::InternalError);
}

}  // namespace
