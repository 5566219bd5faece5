// The whole actor-critic: gradients against finite differences for every encoder, direction and
// trunk; the reference architecture against plain loops; float/double agreement; batch splits
// and threads; initialisation; Save/Load; spec validation.
#include "mira/nn/actor_critic.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <thread>
#include <vector>

#include "mira/core/check.h"
#include "mira/core/error.h"
#include "mira/nn/init.h"
#include "nn/grad_check.h"

namespace {

using mira::core::Rng;
using mira::nn::ActorCritic;
using mira::nn::ActorCriticSpec;
using mira::nn::ActorCriticT;
using mira::nn::ParamTensor;
using mira::nn::testing::Dot;
using mira::nn::testing::MaxRelativeError;
using mira::nn::testing::NumericGradient;
using mira::nn::testing::Uniform;
using Encoder = ActorCriticSpec::Encoder;

// A network small enough to finite-difference every parameter.
ActorCriticSpec SmallSpec(Encoder encoder, bool use_direction, bool shared_trunk) {
  ActorCriticSpec s;
  s.encoder = encoder;
  s.conv_channels = {3, 4, 5};
  s.rgb_tile_channels = 2;
  s.num_states = 9;
  s.mlp_hidden = {6, 5};
  s.use_direction = use_direction;
  s.head_hidden = 6;
  s.shared_trunk = shared_trunk;
  s.num_actions = 3;
  return s;
}

ActorCriticSpec FrozenLakeSpec() {
  ActorCriticSpec s;
  s.encoder = Encoder::kOneHotMlp;
  s.num_states = 64;
  s.use_direction = false;
  s.num_actions = 4;
  return s;
}

ActorCriticSpec RgbSpec() {
  ActorCriticSpec s;
  s.encoder = Encoder::kRgbCnn;
  return s;
}

// Random observations in each encoder's value range: MiniGrid codes 0..10, pixels, states.
std::vector<uint8_t> RandomObs(const ActorCriticSpec& spec, int obs_bytes, int batch, Rng& rng) {
  std::vector<uint8_t> obs(static_cast<size_t>(obs_bytes) * batch);
  const int64_t hi = spec.encoder == Encoder::kSymbolicCnn ? 11
                     : spec.encoder == Encoder::kRgbCnn    ? 256
                                                           : spec.num_states;
  for (uint8_t& b : obs) b = static_cast<uint8_t>(rng.UniformInt(0, hi));
  return obs;
}

std::vector<int> RandomDirs(int batch, Rng& rng) {
  std::vector<int> dirs(batch);
  for (int& d : dirs) d = static_cast<int>(rng.UniformInt(0, 4));
  return dirs;
}

// Moves every parameter off its initial value (biases included, so ReLU pre-activations are not
// exactly zero on blank cells and every term of the gradient matters).
template <typename T>
void Perturb(ActorCriticT<T>& net, double scale, uint64_t seed) {
  Rng rng(seed);
  for (T& p : net.Params()) p += static_cast<T>(scale * mira::nn::StandardNormal(rng));
}

const ParamTensor& Find(const std::vector<ParamTensor>& tensors, const std::string& name) {
  for (const ParamTensor& t : tensors) {
    if (t.name == name) return t;
  }
  FAIL("no tensor " << name);
  return tensors.front();
}

TEST_CASE(
    "ActorCriticT<double> gradients match finite differences for every encoder, "
    "direction and trunk",
    "[nn]") {
  std::vector<ActorCriticSpec> specs;
  for (Encoder e : {Encoder::kSymbolicCnn, Encoder::kRgbCnn, Encoder::kOneHotMlp}) {
    for (bool dir : {false, true}) {
      for (bool shared : {false, true}) specs.push_back(SmallSpec(e, dir, shared));
    }
  }
  // A single conv leaves a 3x3 feature map to flatten; an empty MLP feeds the one-hot state
  // straight to the heads.
  specs.push_back(SmallSpec(Encoder::kSymbolicCnn, true, false));
  specs.back().conv_channels = {3};
  specs.push_back(SmallSpec(Encoder::kOneHotMlp, false, true));
  specs.back().mlp_hidden = {};
  uint64_t seed = 100;
  for (const ActorCriticSpec& spec : specs) {
    INFO(mira::nn::DescribeSpec(spec));
    ActorCriticT<double> net(spec, ++seed);
    Perturb(net, 0.2, seed);
    Rng rng(seed);
    const int batch = 2;
    const std::vector<uint8_t> obs = RandomObs(spec, net.ObsBytes(), batch, rng);
    const std::vector<int> dirs = RandomDirs(batch, rng);
    const std::vector<double> c = Uniform(batch * net.NumActions(), -1, 1, rng);
    const std::vector<double> d = Uniform(batch, -1, 1, rng);
    auto ws = net.MakeWorkspace(batch + 3);  // a larger workspace than the batch is fine
    std::vector<double> logits(batch * net.NumActions()), values(batch);
    auto loss = [&] {
      net.Forward(obs, dirs, batch, *ws, logits, values);
      return Dot(c, logits) + Dot(d, values);
    };
    loss();
    std::vector<double> grads(net.NumParams(), 0.0);
    net.Backward(*ws, c, d, grads);
    CHECK(MaxRelativeError(grads, NumericGradient(net.Params(), loss)) < 1e-6);
  }
}

// One convolution (kernel 2, stride 1) plus ReLU on a single HWC image, from the definition.
std::vector<double> NaiveConvRelu(const std::vector<double>& x, int side, int in_c, int out_c,
                                  const double* w, const double* b) {
  const int out = side - 1;
  std::vector<double> y(out * out * out_c);
  for (int i = 0; i < out; ++i) {
    for (int j = 0; j < out; ++j) {
      for (int o = 0; o < out_c; ++o) {
        double s = b[o];
        for (int ki = 0; ki < 2; ++ki) {
          for (int kj = 0; kj < 2; ++kj) {
            for (int c = 0; c < in_c; ++c) {
              s += w[((ki * 2 + kj) * in_c + c) * out_c + o] *
                   x[((i + ki) * side + j + kj) * in_c + c];
            }
          }
        }
        y[(i * out + j) * out_c + o] = std::max(s, 0.0);
      }
    }
  }
  return y;
}

// tanh(W x + b) or W x + b for one sample.
std::vector<double> NaiveLinear(const std::vector<double>& x, int out, const double* w,
                                const double* b, bool tanh) {
  std::vector<double> y(out);
  for (int o = 0; o < out; ++o) {
    double s = b[o];
    for (size_t i = 0; i < x.size(); ++i) s += w[i * out + o] * x[i];
    y[o] = tanh ? std::tanh(s) : s;
  }
  return y;
}

TEST_CASE(
    "The default symbolic network computes the torch-ac reference architecture plus the "
    "direction (checked against plain loops)",
    "[nn]") {
  const ActorCriticSpec spec;  // defaults: conv 16/32/64, direction, separate 64-unit heads
  ActorCriticT<double> net(spec, 3);
  Perturb(net, 0.05, 3);
  Rng rng(4);
  const std::vector<uint8_t> obs = RandomObs(spec, net.ObsBytes(), 1, rng);
  const std::vector<int> dirs = {2};
  auto ws = net.MakeWorkspace(1);
  std::vector<double> logits(7), values(1);
  net.Forward(obs, dirs, 1, *ws, logits, values);

  const auto& t = net.ParamTensors();
  auto w = [&](const std::string& name) { return net.Params().data() + Find(t, name).offset; };
  std::vector<double> x(obs.begin(), obs.end());  // image[x][y][c] as a 7x7x3 HWC image
  const std::vector<double> a1 = NaiveConvRelu(x, 7, 3, 16, w("conv1.weight"), w("conv1.bias"));
  std::vector<double> pooled(3 * 3 * 16);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      for (int c = 0; c < 16; ++c) {
        double m = -1e300;
        for (int ki = 0; ki < 2; ++ki) {
          for (int kj = 0; kj < 2; ++kj)
            m = std::max(m, a1[((2 * i + ki) * 6 + 2 * j + kj) * 16 + c]);
        }
        pooled[(i * 3 + j) * 16 + c] = m;
      }
    }
  }
  const std::vector<double> a2 =
      NaiveConvRelu(pooled, 3, 16, 32, w("conv2.weight"), w("conv2.bias"));
  std::vector<double> features = NaiveConvRelu(a2, 2, 32, 64, w("conv3.weight"), w("conv3.bias"));
  REQUIRE(features.size() == 64);
  for (int k = 0; k < 4; ++k) features.push_back(k == dirs[0] ? 1.0 : 0.0);
  const auto ha = NaiveLinear(features, 64, w("actor_hidden.weight"), w("actor_hidden.bias"), true);
  const auto ref_logits = NaiveLinear(ha, 7, w("actor_out.weight"), w("actor_out.bias"), false);
  const auto hc =
      NaiveLinear(features, 64, w("critic_hidden.weight"), w("critic_hidden.bias"), true);
  const auto ref_value = NaiveLinear(hc, 1, w("critic_out.weight"), w("critic_out.bias"), false);
  for (int a = 0; a < 7; ++a) CHECK(logits[a] == Approx(ref_logits[a]).margin(1e-12));
  CHECK(values[0] == Approx(ref_value[0]).margin(1e-12));
}

TEST_CASE("Without the direction the default symbolic network has torch-ac's 19,384 parameters",
          "[nn]") {
  ActorCriticSpec spec;
  spec.use_direction = false;
  const ActorCritic net(spec, 1);
  CHECK(net.NumParams() == 19384);
  CHECK(net.FeatureSize() == 64);
  CHECK(net.ObsBytes() == 147);
  spec.use_direction = true;
  CHECK(ActorCritic(spec, 1).NumParams() == 19384 + 2 * 4 * 64);
  CHECK(ActorCritic(RgbSpec(), 1).ObsBytes() == 56 * 56 * 3);
  CHECK(ActorCritic(FrozenLakeSpec(), 1).ObsBytes() == 1);
}

TEST_CASE(
    "Float and double networks from one seed start equal and agree on outputs and "
    "gradients",
    "[nn]") {
  ActorCriticSpec shared;
  shared.shared_trunk = true;
  for (const ActorCriticSpec& spec : {ActorCriticSpec{}, shared, RgbSpec(), FrozenLakeSpec()}) {
    INFO(mira::nn::DescribeSpec(spec));
    ActorCriticT<float> f(spec, 42);
    ActorCriticT<double> d(spec, 42);
    REQUIRE(f.NumParams() == d.NumParams());
    bool same_init = true;
    for (int i = 0; i < f.NumParams(); ++i)
      same_init &= f.Params()[i] == static_cast<float>(d.Params()[i]);
    CHECK(same_init);
    // Train-like parameters: biases and larger policy weights matter too.
    Perturb(d, 0.05, 7);
    for (int i = 0; i < f.NumParams(); ++i) f.Params()[i] = static_cast<float>(d.Params()[i]);
    for (int i = 0; i < d.NumParams(); ++i) d.Params()[i] = f.Params()[i];

    Rng rng(8);
    const int batch = 8;
    const auto obs = RandomObs(spec, f.ObsBytes(), batch, rng);
    const auto dirs = RandomDirs(batch, rng);
    const int a = f.NumActions();
    auto wf = f.MakeWorkspace(batch);
    auto wd = d.MakeWorkspace(batch);
    std::vector<float> lf(batch * a), vf(batch);
    std::vector<double> ld(batch * a), vd(batch);
    f.Forward(obs, dirs, batch, *wf, lf, vf);
    d.Forward(obs, dirs, batch, *wd, ld, vd);
    for (int i = 0; i < batch * a; ++i) CHECK(lf[i] == Approx(ld[i]).margin(1e-5).epsilon(1e-5));
    for (int i = 0; i < batch; ++i) CHECK(vf[i] == Approx(vd[i]).margin(1e-5).epsilon(1e-5));

    const std::vector<double> cd = Uniform(batch * a, -1, 1, rng), dd = Uniform(batch, -1, 1, rng);
    const std::vector<float> cf(cd.begin(), cd.end()), df(dd.begin(), dd.end());
    std::vector<float> gf(f.NumParams(), 0.0f);
    std::vector<double> gd(d.NumParams(), 0.0);
    f.Backward(*wf, cf, df, gf);
    d.Backward(*wd, std::vector<double>(cf.begin(), cf.end()),
               std::vector<double>(df.begin(), df.end()), gd);
    double scale = 0, worst = 0;
    for (int i = 0; i < d.NumParams(); ++i) {
      scale = std::max(scale, std::abs(gd[i]));
      worst = std::max(worst, std::abs(gf[i] - gd[i]));
    }
    CHECK(worst <= 1e-5 * scale);
  }
}

TEST_CASE(
    "A batch split across workspaces and threads reproduces single-thread results bit for "
    "bit, and the whole batch to rounding",
    "[nn]") {
  ActorCritic net(ActorCriticSpec{}, 9);
  Perturb(net, 0.05, 9);
  Rng rng(10);
  const int batch = 24, half = 12, a = net.NumActions();
  const auto obs = RandomObs(net.spec(), net.ObsBytes(), batch, rng);
  const auto dirs = RandomDirs(batch, rng);
  std::vector<float> dlogits(batch * a), dvalues(batch);
  for (float& x : dlogits) x = static_cast<float>(rng.UniformDouble() - 0.5);
  for (float& x : dvalues) x = static_cast<float>(rng.UniformDouble() - 0.5);
  const size_t ob = net.ObsBytes();

  // Forward + backward of half `k` into its own gradient buffer.
  struct Part {
    std::vector<float> logits, values, grads;
  };
  auto run_half = [&](int k, ActorCritic::Workspace& ws, Part& out) {
    out.logits.assign(half * a, 0.0f);
    out.values.assign(half, 0.0f);
    out.grads.assign(net.NumParams(), 0.0f);
    const std::span<const uint8_t> o(obs.data() + k * half * ob, half * ob);
    const std::span<const int> dd(dirs.data() + k * half, half);
    net.Forward(o, dd, half, ws, out.logits, out.values);
    net.Backward(ws, std::span<const float>(dlogits).subspan(k * half * a, half * a),
                 std::span<const float>(dvalues).subspan(k * half, half), out.grads);
  };
  auto ws0 = net.MakeWorkspace(half), ws1 = net.MakeWorkspace(half);
  Part serial[2], threaded[2];
  run_half(0, *ws0, serial[0]);
  run_half(1, *ws0, serial[1]);  // one workspace reused
  std::thread t0([&] { run_half(0, *ws0, threaded[0]); });
  std::thread t1([&] { run_half(1, *ws1, threaded[1]); });
  t0.join();
  t1.join();
  for (int k = 0; k < 2; ++k) {
    CHECK(serial[k].logits == threaded[k].logits);
    CHECK(serial[k].values == threaded[k].values);
    CHECK(serial[k].grads == threaded[k].grads);
  }

  auto ws = net.MakeWorkspace(batch);
  std::vector<float> logits(batch * a), values(batch), grads(net.NumParams(), 0.0f);
  net.Forward(obs, dirs, batch, *ws, logits, values);
  net.Backward(*ws, dlogits, dvalues, grads);
  for (int i = 0; i < half * a; ++i) {
    CHECK(logits[i] == Approx(serial[0].logits[i]).margin(1e-6));
    CHECK(logits[half * a + i] == Approx(serial[1].logits[i]).margin(1e-6));
  }
  double worst = 0, scale = 0;
  for (int i = 0; i < net.NumParams(); ++i) {
    const double split = static_cast<double>(serial[0].grads[i]) + serial[1].grads[i];
    worst = std::max(worst, std::abs(split - grads[i]));
    scale = std::max(scale, std::abs(static_cast<double>(grads[i])));
  }
  CHECK(worst <= 1e-5 * scale);
}

TEST_CASE("Backward adds into the gradient buffer and can be repeated for one Forward", "[nn]") {
  ActorCriticT<double> net(SmallSpec(Encoder::kSymbolicCnn, true, false), 11);
  Rng rng(11);
  const int batch = 3, a = net.NumActions();
  const auto obs = RandomObs(net.spec(), net.ObsBytes(), batch, rng);
  const auto dirs = RandomDirs(batch, rng);
  const auto c = Uniform(batch * a, -1, 1, rng), d = Uniform(batch, -1, 1, rng);
  auto ws = net.MakeWorkspace(batch);
  std::vector<double> logits(batch * a), values(batch);
  net.Forward(obs, dirs, batch, *ws, logits, values);
  std::vector<double> once(net.NumParams(), 0.0), twice(net.NumParams(), 0.0);
  net.Backward(*ws, c, d, once);
  net.Backward(*ws, c, d, twice);
  net.Backward(*ws, c, d, twice);
  for (int i = 0; i < net.NumParams(); ++i) CHECK(twice[i] == Approx(2 * once[i]).margin(1e-15));
}

TEST_CASE(
    "Initialisation is orthogonal with the PPO gains, biases are zero, and tensors tile "
    "the parameter vector",
    "[nn]") {
  ActorCriticSpec shared;
  shared.shared_trunk = true;
  for (const ActorCriticSpec& spec : {ActorCriticSpec{}, shared, RgbSpec(), FrozenLakeSpec()}) {
    INFO(mira::nn::DescribeSpec(spec));
    const ActorCriticT<double> net(spec, 5);
    int next = 0;
    for (const ParamTensor& t : net.ParamTensors()) {
      INFO(t.name);
      CHECK(t.offset == next);
      next = t.offset + t.Size();
      const double* p = net.Params().data() + t.offset;
      if (t.is_bias) {
        for (int i = 0; i < t.Size(); ++i) CHECK(p[i] == 0.0);
        continue;
      }
      const bool policy = t.name == "actor_out.weight";
      const bool value = t.name == "critic_out.weight";
      const double gain = policy ? 0.01 : value ? 1.0 : std::sqrt(2.0);
      CHECK(t.init_gain == Approx(gain));
      // Gram matrix of the shorter side: gain^2 I.
      const bool by_rows = t.rows <= t.cols;
      const int k = by_rows ? t.rows : t.cols, len = by_rows ? t.cols : t.rows;
      // Column-major storage: entry (r, c) is p[c * rows + r].
      auto at = [&](int vec, int i) { return by_rows ? p[i * t.rows + vec] : p[vec * t.rows + i]; };
      double worst = 0;
      for (int u = 0; u < k; ++u) {
        for (int v = 0; v < k; ++v) {
          double s = 0;
          for (int i = 0; i < len; ++i) s += at(u, i) * at(v, i);
          worst = std::max(worst, std::abs(s - (u == v ? gain * gain : 0.0)));
        }
      }
      CHECK(worst < 1e-12);
    }
    CHECK(next == net.NumParams());
  }
}

TEST_CASE(
    "torch-ac's init: unit-norm Gaussian Linear rows with zero biases, PyTorch's uniform conv "
    "init, and networks that load either way",
    "[nn]") {
  for (const ActorCriticSpec& base : {ActorCriticSpec{}, RgbSpec(), FrozenLakeSpec()}) {
    ActorCriticSpec spec = base;
    spec.init = ActorCriticSpec::Init::kTorchAc;
    INFO(mira::nn::DescribeSpec(spec));
    const ActorCriticT<double> net(spec, 5);
    for (const ParamTensor& t : net.ParamTensors()) {
      INFO(t.name);
      const double* p = net.Params().data() + t.offset;
      const bool conv = t.name.rfind("conv", 0) == 0 || t.name.rfind("rgb_tile", 0) == 0;
      CHECK((t.conv_fan_in > 0) == conv);
      if (conv) {
        // U(-b, b), b = 1/sqrt(fan_in): inside the bound, spread over it, biases included.
        const double bound = 1.0 / std::sqrt(static_cast<double>(t.conv_fan_in));
        double lo = 1, hi = -1, sum_sq = 0;
        for (int i = 0; i < t.Size(); ++i) {
          lo = std::min(lo, p[i]), hi = std::max(hi, p[i]);
          sum_sq += p[i] * p[i];
        }
        CHECK(lo >= -bound);
        CHECK(hi <= bound);
        if (t.Size() >= 200) {
          CHECK(lo < -0.9 * bound);
          CHECK(hi > 0.9 * bound);
          CHECK(sum_sq / t.Size() == Approx(bound * bound / 3).epsilon(0.15));
        }
      } else if (t.is_bias) {
        for (int i = 0; i < t.Size(); ++i) CHECK(p[i] == 0.0);
      } else {
        // Entry (r, c) is p[c * rows + r]; every row (output unit) has length 1.
        for (int r = 0; r < t.rows; ++r) {
          double norm = 0;
          for (int c = 0; c < t.cols; ++c) norm += p[c * t.rows + r] * p[c * t.rows + r];
          CHECK(norm == Approx(1.0).epsilon(1e-12));
        }
      }
    }
    // The init is not part of what a saved network is: either spec loads the other's blob.
    ActorCriticT<double> other(base, 9);
    other.Load(net.Save());
    CHECK(std::equal(other.Params().begin(), other.Params().end(), net.Params().begin()));
  }
}

TEST_CASE("The same seed gives the same parameters and another seed other ones", "[nn]") {
  const ActorCritic a(ActorCriticSpec{}, 1), b(ActorCriticSpec{}, 1), c(ActorCriticSpec{}, 2);
  CHECK(std::equal(a.Params().begin(), a.Params().end(), b.Params().begin()));
  CHECK_FALSE(std::equal(a.Params().begin(), a.Params().end(), c.Params().begin()));
}

TEST_CASE("Save/Load round-trips parameters and refuses blobs from another spec or corrupt ones",
          "[nn]") {
  const ActorCriticSpec spec;
  ActorCritic a(spec, 1), b(spec, 2);
  Perturb(a, 0.1, 1);
  const std::string blob = a.Save();
  b.Load(blob);
  CHECK(std::equal(a.Params().begin(), a.Params().end(), b.Params().begin()));

  // A float blob loads into the double network.
  ActorCriticT<double> d(spec, 3);
  d.Load(blob);
  CHECK(d.Params()[100] == static_cast<double>(a.Params()[100]));

  // Fields the encoder ignores do not make specs differ.
  ActorCriticSpec unused = spec;
  unused.mlp_hidden = {7, 7};
  unused.num_states = 12;
  ActorCritic(unused, 1).Load(blob);

  ActorCriticSpec other = spec;
  other.head_hidden = 32;
  ActorCritic c(other, 1);
  const std::vector<float> before(c.Params().begin(), c.Params().end());
  CHECK_THROWS_WITH(c.Load(blob), Catch::Contains("head=64") && Catch::Contains("head=32"));
  CHECK(std::equal(before.begin(), before.end(), c.Params().begin()));  // unchanged

  std::string corrupt = blob;
  corrupt[corrupt.size() / 2] ^= 0x10;
  CHECK_THROWS_WITH(b.Load(corrupt), Catch::Contains("checksum"));
  CHECK_THROWS_AS(b.Load(blob.substr(0, 40)), mira::core::RuntimeError);
  CHECK_THROWS_WITH(b.Load(std::string(100, 'x')), Catch::Contains("missing the tag"));
}

TEST_CASE("Encoder names round-trip and unknown names are rejected", "[nn]") {
  for (Encoder e : {Encoder::kSymbolicCnn, Encoder::kRgbCnn, Encoder::kOneHotMlp}) {
    CHECK(mira::nn::EncoderFromName(mira::nn::EncoderName(e)) == e);
  }
  CHECK_FALSE(mira::nn::EncoderFromName("resnet").has_value());
}

TEST_CASE("Specs that cannot be built are refused with a ConfigError naming the field", "[nn]") {
  ActorCriticSpec s;
  s.conv_channels = {};
  CHECK_THROWS_WITH(ActorCritic(s, 1), Catch::Contains("conv_channels"));
  s.conv_channels = {8, 8, 8, 8};
  CHECK_THROWS_AS(ActorCritic(s, 1), mira::core::ConfigError);
  s = FrozenLakeSpec();
  s.num_states = 0;
  CHECK_THROWS_WITH(ActorCritic(s, 1), Catch::Contains("num_states"));
  s = ActorCriticSpec{};
  s.num_actions = 0;
  CHECK_THROWS_WITH(ActorCritic(s, 1), Catch::Contains("num_actions"));
}

TEST_CASE("Forward and Backward refuse misuse of workspaces and buffers", "[nn]") {
  const ActorCritic net(ActorCriticSpec{}, 1);
  const ActorCritic other(FrozenLakeSpec(), 1);
  auto ws = net.MakeWorkspace(2);
  auto foreign = other.MakeWorkspace(2);
  std::vector<uint8_t> obs(3 * 147, 1);
  std::vector<int> dirs(3, 0);
  std::vector<float> logits(3 * 7), values(3), grads(net.NumParams());
  using mira::core::InternalError;
  CHECK_THROWS_AS(net.Backward(*ws, std::span<const float>(logits).first(14),
                               std::span<const float>(values).first(2), grads),
                  InternalError);  // before any Forward
  CHECK_THROWS_AS(net.Forward(obs, dirs, 3, *ws, logits, values), InternalError);  // too big
  const std::span<const uint8_t> two(obs.data(), 2 * 147);
  CHECK_THROWS_AS(
      net.Forward(two, std::span<const int>(dirs).first(2), 2, *foreign,
                  std::span<float>(logits).first(14), std::span<float>(values).first(2)),
      InternalError);
  dirs[0] = 4;
  CHECK_THROWS_AS(
      net.Forward(two, std::span<const int>(dirs).first(2), 2, *ws,
                  std::span<float>(logits).first(14), std::span<float>(values).first(2)),
      InternalError);  // direction out of range
}

}  // namespace

TEST_CASE("ForwardFlops counts two per multiply-add of the symbolic network's layers",
          "[nn][flops]") {
  // By hand, for the default symbolic CNN (conv 2x2 to 16 channels on 7x7x3, max-pool 2x2, conv
  // 2x2 to 32, conv 2x2 to 64; heads of 64 on the 64 features and 4 directions):
  //   conv1 6x6x16 outputs x 12 inputs, conv2 2x2x32 x 64, conv3 1x1x64 x 128,
  //   actor and critic hidden 68 -> 64, logits 64 -> 7, value 64 -> 1.
  const double by_hand =
      2.0 * (6 * 6 * 16 * 12 + 2 * 2 * 32 * 64 + 64 * 128 + 2 * 68 * 64 + 64 * 7 + 64 * 1);
  mira::nn::ActorCriticSpec spec;
  mira::nn::ActorCritic net(spec, 1);
  CHECK(net.ForwardFlops() == by_hand);
  spec.shared_trunk = true;  // one hidden layer for both heads
  CHECK(mira::nn::ActorCritic(spec, 1).ForwardFlops() == by_hand - 2.0 * 68 * 64);
}
