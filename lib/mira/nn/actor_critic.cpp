#include "mira/nn/actor_critic.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cstring>

#include "mira/core/check.h"
#include "mira/core/error.h"
#include "mira/core/rng.h"
#include "mira/nn/blob.h"
#include "mira/nn/init.h"

namespace mira::nn {

namespace {

using Encoder = ActorCriticSpec::Encoder;

constexpr std::string_view kNetMagic{"mira.net", 8};
constexpr uint32_t kNetVersion = 1;
constexpr uint32_t kMaxListEntries = 64;  // sanity bound on list lengths read from a blob

[[noreturn]] void SpecError(const std::string& message) {
  throw core::ConfigError(fmt::format("network spec: {}", message));
}

void WriteList(BlobWriter& out, const std::vector<int>& values) {
  out.U32(static_cast<uint32_t>(values.size()));
  for (int v : values) out.I32(v);
}

std::vector<int> ReadList(BlobReader& in) {
  const uint32_t n = in.U32();
  if (n > kMaxListEntries) in.Fail(fmt::format("implausible list length {}", n));
  std::vector<int> values(n);
  for (int& v : values) v = in.I32();
  return values;
}

void WriteSpec(BlobWriter& out, const ActorCriticSpec& spec) {
  out.U32(static_cast<uint32_t>(spec.encoder));
  out.I32(spec.num_states);
  WriteList(out, spec.conv_channels);
  out.I32(spec.rgb_tile_channels);
  WriteList(out, spec.mlp_hidden);
  out.U8(spec.use_direction ? 1 : 0);
  out.I32(spec.head_hidden);
  out.U8(spec.shared_trunk ? 1 : 0);
  out.I32(spec.num_actions);
}

ActorCriticSpec ReadSpec(BlobReader& in) {
  ActorCriticSpec spec;
  const uint32_t encoder = in.U32();
  if (encoder > static_cast<uint32_t>(Encoder::kOneHotMlp)) {
    in.Fail(fmt::format("unknown encoder {}", encoder));
  }
  spec.encoder = static_cast<Encoder>(encoder);
  spec.num_states = in.I32();
  spec.conv_channels = ReadList(in);
  spec.rgb_tile_channels = in.I32();
  spec.mlp_hidden = ReadList(in);
  spec.use_direction = in.U8() != 0;
  spec.head_hidden = in.I32();
  spec.shared_trunk = in.U8() != 0;
  spec.num_actions = in.I32();
  return spec;
}

}  // namespace

const char* EncoderName(Encoder encoder) {
  switch (encoder) {
    case Encoder::kSymbolicCnn: return "symbolic_cnn";
    case Encoder::kRgbCnn: return "rgb_cnn";
    case Encoder::kOneHotMlp: return "one_hot_mlp";
  }
  return "unknown";
}

std::optional<Encoder> EncoderFromName(std::string_view name) {
  for (Encoder e : {Encoder::kSymbolicCnn, Encoder::kRgbCnn, Encoder::kOneHotMlp}) {
    if (name == EncoderName(e)) return e;
  }
  return std::nullopt;
}

void ValidateSpec(const ActorCriticSpec& spec) {
  if (spec.num_actions < 1)
    SpecError(fmt::format("num_actions must be >= 1, got {}", spec.num_actions));
  if (spec.head_hidden < 1)
    SpecError(fmt::format("head_hidden must be >= 1, got {}", spec.head_hidden));
  switch (spec.encoder) {
    case Encoder::kSymbolicCnn:
    case Encoder::kRgbCnn:
      // 7x7 -> conv 6x6 -> pool 3x3 -> each further 2x2 conv takes one: at most 3 convs.
      if (spec.conv_channels.empty() || spec.conv_channels.size() > 3) {
        SpecError(fmt::format("conv_channels needs 1 to 3 entries for the 7x7 view, got {}",
                              spec.conv_channels.size()));
      }
      for (int c : spec.conv_channels) {
        if (c < 1) SpecError(fmt::format("conv_channels entries must be >= 1, got {}", c));
      }
      if (spec.encoder == Encoder::kRgbCnn && spec.rgb_tile_channels < 1) {
        SpecError(fmt::format("rgb_tile_channels must be >= 1, got {}", spec.rgb_tile_channels));
      }
      break;
    case Encoder::kOneHotMlp:
      // The state index arrives as one byte.
      if (spec.num_states < 1 || spec.num_states > 256) {
        SpecError(fmt::format("num_states must be in [1, 256] for the one-hot encoder, got {}",
                              spec.num_states));
      }
      for (int h : spec.mlp_hidden) {
        if (h < 1) SpecError(fmt::format("mlp_hidden entries must be >= 1, got {}", h));
      }
      break;
    default: SpecError(fmt::format("unknown encoder {}", static_cast<int>(spec.encoder)));
  }
}

ActorCriticSpec CanonicalSpec(const ActorCriticSpec& spec) {
  ActorCriticSpec c = spec;
  if (c.encoder != Encoder::kOneHotMlp) {
    c.num_states = 0;
    c.mlp_hidden.clear();
  } else {
    c.conv_channels.clear();
  }
  if (c.encoder != Encoder::kRgbCnn) c.rgb_tile_channels = 0;
  return c;
}

std::string DescribeSpec(const ActorCriticSpec& spec) {
  std::string encoder = EncoderName(spec.encoder);
  switch (spec.encoder) {
    case Encoder::kSymbolicCnn:
      encoder += fmt::format(" conv=[{}]", fmt::join(spec.conv_channels, ","));
      break;
    case Encoder::kRgbCnn:
      encoder += fmt::format(" tile={} conv=[{}]", spec.rgb_tile_channels,
                             fmt::join(spec.conv_channels, ","));
      break;
    case Encoder::kOneHotMlp:
      encoder +=
          fmt::format(" states={} mlp=[{}]", spec.num_states, fmt::join(spec.mlp_hidden, ","));
      break;
  }
  return fmt::format("{} direction={} head={} trunk={} actions={}", encoder,
                     spec.use_direction ? "yes" : "no", spec.head_hidden,
                     spec.shared_trunk ? "shared" : "separate", spec.num_actions);
}

template <typename T>
void ActorCriticT<T>::AddTensor(const std::string& name, int rows, int cols, bool is_bias,
                                double gain) {
  const int offset = tensors_.empty() ? 0 : tensors_.back().offset + tensors_.back().Size();
  tensors_.push_back({name, offset, rows, cols, is_bias, is_bias ? 0.0 : gain});
}

template <typename T>
int ActorCriticT<T>::AddTensors(const std::string& name, int rows, int cols, double gain,
                                bool conv) {
  AddTensor(name + ".weight", rows, cols, false, gain);
  const int weight = tensors_.back().offset;
  AddTensor(name + ".bias", rows, 1, true, 0.0);
  if (conv) {
    tensors_.end()[-1].conv_fan_in = cols;
    tensors_.end()[-2].conv_fan_in = cols;
  }
  return weight;
}

template <typename T>
ActorCriticT<T>::ActorCriticT(const ActorCriticSpec& spec, uint64_t seed)
    : spec_(CanonicalSpec(spec)) {
  ValidateSpec(spec_);
  // Convolutions of the symbolic stack on an image: the first is followed by the max-pool.
  auto add_cnn = [&](ImageShape image) {
    for (size_t j = 0; j < spec_.conv_channels.size(); ++j) {
      Layer conv;
      conv.kind = Layer::Kind::kConv;
      conv.conv = {image, spec_.conv_channels[j], 2, 1, 0};
      conv.relu = true;
      conv.in_size = image.Size();
      image = conv.conv.Out();
      conv.out_size = image.Size();
      conv.weight = AddTensors(fmt::format("conv{}", j + 1), conv.conv.out_channels,
                               conv.conv.PatchSize(), kHiddenGain, true);
      conv.bias = conv.weight + conv.conv.WeightSize();
      encoder_.push_back(conv);
      if (j == 0) {
        Layer pool;
        pool.kind = Layer::Kind::kMaxPool;
        pool.pool = {image, 2, 2};
        pool.in_size = image.Size();
        image = pool.pool.Out();
        pool.out_size = image.Size();
        encoder_.push_back(pool);
      }
    }
  };
  switch (spec_.encoder) {
    case Encoder::kSymbolicCnn:
      input_size_ = kSymbolicSide * kSymbolicSide * kSymbolicChannels;
      add_cnn({kSymbolicSide, kSymbolicSide, kSymbolicChannels});
      break;
    case Encoder::kRgbCnn: {
      input_size_ = kRgbSide * kRgbSide * kRgbChannels;
      Layer tile;
      tile.kind = Layer::Kind::kConv;
      // The 8x8 stride-8 tile convolution of the 56x56x3 view, computed as a 1x1 convolution
      // of the view rearranged into 7x7 tiles of 192 values (TilesToScalars in Forward): the
      // same weights, patches and sums in the same order, without an im2col copy.
      constexpr int kTiles = kRgbSide / kRgbTile;
      tile.conv = {
          {kTiles, kTiles, kRgbTile * kRgbTile * kRgbChannels}, spec_.rgb_tile_channels, 1, 1, 0};
      tile.relu = true;
      tile.in_size = input_size_;
      tile.out_size = tile.conv.Out().Size();
      tile.weight =
          AddTensors("rgb_tile", tile.conv.out_channels, tile.conv.PatchSize(), kHiddenGain, true);
      tile.bias = tile.weight + tile.conv.WeightSize();
      encoder_.push_back(tile);
      add_cnn(tile.conv.Out());
      break;
    }
    case Encoder::kOneHotMlp: {
      input_size_ = spec_.num_states;
      int in = input_size_;
      for (size_t j = 0; j < spec_.mlp_hidden.size(); ++j) {
        Layer fc;
        fc.kind = Layer::Kind::kLinear;
        fc.linear = {in, spec_.mlp_hidden[j]};
        fc.relu = true;
        fc.in_size = in;
        fc.out_size = fc.linear.out;
        fc.weight = AddTensors(fmt::format("mlp{}", j + 1), fc.linear.out, in, kHiddenGain);
        fc.bias = fc.weight + fc.linear.out * in;
        encoder_.push_back(fc);
        in = fc.out_size;
      }
      break;
    }
  }
  feature_size_ = encoder_.empty() ? input_size_ : encoder_.back().out_size;
  head_in_size_ = feature_size_ + (spec_.use_direction ? kNumDirections : 0);
  const int h = spec_.head_hidden;
  const int a = spec_.num_actions;
  if (!spec_.shared_trunk) {
    hidden_a_ = {head_in_size_, h};
    hidden_a_w_ = AddTensors("actor_hidden", h, head_in_size_, kHiddenGain);
    hidden_a_b_ = hidden_a_w_ + h * head_in_size_;
    out_a_ = {h, a};
    out_a_w_ = AddTensors("actor_out", a, h, kPolicyGain);
    out_a_b_ = out_a_w_ + a * h;
    hidden_c_ = {head_in_size_, h};
    hidden_c_w_ = AddTensors("critic_hidden", h, head_in_size_, kHiddenGain);
    hidden_c_b_ = hidden_c_w_ + h * head_in_size_;
    out_c_ = {h, 1};
    out_c_w_ = AddTensors("critic_out", 1, h, kValueGain);
    out_c_b_ = out_c_w_ + h;
  } else {
    // One hidden layer read by both outputs.
    hidden_a_ = {head_in_size_, h};
    hidden_a_w_ = AddTensors("trunk", h, head_in_size_, kHiddenGain);
    hidden_a_b_ = hidden_a_w_ + h * head_in_size_;
    out_a_ = {h, a};
    out_a_w_ = AddTensors("actor_out", a, h, kPolicyGain);
    out_a_b_ = out_a_w_ + a * h;
    out_c_ = {h, 1};
    out_c_w_ = AddTensors("critic_out", 1, h, kValueGain);
    out_c_b_ = out_c_w_ + h;
  }
  params_.assign(tensors_.back().offset + tensors_.back().Size(), T(0));
  InitParams(seed);
}

template <typename T>
void ActorCriticT<T>::InitParams(uint64_t seed) {
  std::vector<double> values;
  const bool torch_ac = spec_.init == ActorCriticSpec::Init::kTorchAc;
  for (const ParamTensor& t : tensors_) {
    values.assign(t.Size(), 0.0);
    core::Rng rng(core::DeriveSeed(seed, t.name));
    if (torch_ac && t.conv_fan_in > 0) {
      PyTorchConvInit(t.conv_fan_in, rng, values);
    } else if (torch_ac && !t.is_bias) {
      NormalisedRowsInit(t.rows, t.cols, rng, values);
    } else if (!t.is_bias) {
      OrthogonalInit(t.rows, t.cols, t.init_gain, rng, values);
    }
    for (int i = 0; i < t.Size(); ++i) params_[t.offset + i] = static_cast<T>(values[i]);
  }
}

template <typename T>
double ActorCriticT<T>::ForwardFlops() const {
  double flops = 0.0;
  for (const Layer& l : encoder_) {
    if (l.kind == Layer::Kind::kConv) {
      flops += 2.0 * l.conv.Out().Size() * l.conv.PatchSize();
    } else if (l.kind == Layer::Kind::kLinear) {
      flops += 2.0 * l.linear.in * l.linear.out;
    }
  }
  const auto linear = [](const LinearShape& s) { return 2.0 * s.in * s.out; };
  flops += linear(hidden_a_) + linear(out_a_) + linear(out_c_);
  if (!spec_.shared_trunk) flops += linear(hidden_c_);
  return flops;
}

template <typename T>
int ActorCriticT<T>::ObsBytes() const {
  switch (spec_.encoder) {
    case Encoder::kSymbolicCnn: return kSymbolicSide * kSymbolicSide * kSymbolicChannels;
    case Encoder::kRgbCnn: return kRgbSide * kRgbSide * kRgbChannels;
    case Encoder::kOneHotMlp: return 1;
  }
  return 0;
}

template <typename T>
std::unique_ptr<typename ActorCriticT<T>::Workspace> ActorCriticT<T>::MakeWorkspace(
    int max_batch) const {
  MIRA_CHECK(max_batch > 0, "a workspace needs a positive batch");
  std::unique_ptr<Workspace> ws(new Workspace());
  ws->spec_ = spec_;
  ws->max_batch_ = max_batch;
  // Every buffer starts on a 64-byte boundary: one cache line, one AVX-512 register.
  constexpr size_t kAlign = AlignedBuffer<T>::kAlignment / sizeof(T);
  const size_t mb = static_cast<size_t>(max_batch);
  size_t total = 0;
  auto take = [&](size_t count) {
    const size_t at = total;
    total += (count + kAlign - 1) / kAlign * kAlign;
    return at;
  };
  ws->input_ = take(input_size_ * mb);
  size_t max_grad = static_cast<size_t>(head_in_size_);
  size_t max_cols = 0;
  for (const Layer& layer : encoder_) {
    ws->act_.push_back(take(layer.out_size * mb));
    ws->cols_.push_back(layer.kind == Layer::Kind::kConv ? take(layer.conv.ColsSize(max_batch))
                                                         : 0);
    if (layer.kind == Layer::Kind::kConv) {
      max_cols = std::max(max_cols, static_cast<size_t>(layer.conv.ColsSize(max_batch)));
    }
    max_grad = std::max(
        {max_grad, static_cast<size_t>(layer.in_size), static_cast<size_t>(layer.out_size)});
  }
  const size_t h = spec_.head_hidden;
  const size_t a = spec_.num_actions;
  ws->dir_ = take(kNumDirections * mb);
  ws->cat_ = take(head_in_size_ * mb);
  ws->hidden_a_ = take(h * mb);
  ws->hidden_c_ = take(h * mb);
  ws->out_ = take(a * mb);
  ws->values_ = take(mb);
  ws->dout_ = take(a * mb);
  ws->dvalues_ = take(mb);
  ws->dhidden_a_ = take(h * mb);
  ws->dhidden_c_ = take(h * mb);
  ws->dhead_ = take(head_in_size_ * mb);
  ws->grad0_ = take(max_grad * mb);
  ws->grad1_ = take(max_grad * mb);
  ws->dcols_ = take(max_cols);
  ws->grads_ = take(params_.size());
  ws->storage_.Assign(total, T(0));
  return ws;
}

template <typename T>
void ActorCriticT<T>::CheckWorkspace(const Workspace& ws) const {
  MIRA_CHECK(ws.spec_ == spec_, "workspace made for another network spec");
}

template <typename T>
void ActorCriticT<T>::Forward(std::span<const uint8_t> obs, std::span<const int> dirs, int batch,
                              Workspace& ws, std::span<T> logits, std::span<T> values) const {
  CheckWorkspace(ws);
  ws.batch_ = -1;  // until this pass completes, Backward has nothing to work on
  MIRA_CHECK(batch >= 0 && batch <= ws.max_batch_, "batch larger than the workspace");
  const size_t n = static_cast<size_t>(batch);
  const size_t a = static_cast<size_t>(spec_.num_actions);
  MIRA_CHECK(obs.size() == n * ObsBytes(), "observation bytes");
  MIRA_CHECK(!spec_.use_direction || dirs.size() == n, "one direction per sample");
  MIRA_CHECK(logits.size() == n * a, "logits size");
  MIRA_CHECK(values.size() == n, "values size");
  auto buf = [&](size_t offset, size_t count) { return std::span<T>(ws.At(offset), count); };

  // Observation bytes to scalars.
  std::span<T> input = buf(ws.input_, n * input_size_);
  switch (spec_.encoder) {
    case Encoder::kSymbolicCnn: BytesToScalars<T>(obs, T(1), input); break;
    case Encoder::kRgbCnn:
      TilesToScalars<T>({kRgbSide, kRgbSide, kRgbChannels}, kRgbTile, batch, obs, T(1) / T(255),
                        input);
      break;
    case Encoder::kOneHotMlp:
      std::fill(input.begin(), input.end(), T(0));
      for (size_t i = 0; i < n; ++i) {
        MIRA_CHECK(obs[i] < spec_.num_states, "state index out of range");
        input[i * input_size_ + obs[i]] = T(1);
      }
      break;
  }

  // Encoder.
  std::span<const T> x = input;
  for (size_t i = 0; i < encoder_.size(); ++i) {
    const Layer& layer = encoder_[i];
    std::span<T> y = buf(ws.act_[i], n * layer.out_size);
    switch (layer.kind) {
      case Layer::Kind::kConv: {
        auto forward = layer.relu ? Conv2dReluForward<T> : Conv2dForward<T>;
        forward(layer.conv, batch, x, P(layer.weight, layer.conv.WeightSize()),
                P(layer.bias, layer.conv.out_channels),
                buf(ws.cols_[i], layer.conv.ColsSize(batch)), y);
        break;
      }
      case Layer::Kind::kMaxPool: MaxPool2dForward<T>(layer.pool, batch, x, y); break;
      case Layer::Kind::kLinear:
        LinearForward<T>(layer.linear, batch, x,
                         P(layer.weight, static_cast<size_t>(layer.linear.out) * layer.linear.in),
                         P(layer.bias, layer.linear.out), y);
        break;
    }
    if (layer.relu && layer.kind != Layer::Kind::kConv) Relu<T>(y);  // convs fuse theirs
    x = y;
  }

  // Direction.
  std::span<const T> head_in = x;
  if (spec_.use_direction) {
    std::span<T> dir = buf(ws.dir_, n * kNumDirections);
    OneHot<T>(dirs, kNumDirections, dir);
    std::span<T> cat = buf(ws.cat_, n * head_in_size_);
    ConcatForward<T>(batch, feature_size_, kNumDirections, x, dir, cat);
    head_in = cat;
  }

  // Heads.
  const size_t h = spec_.head_hidden;
  std::span<T> hidden_a = buf(ws.hidden_a_, n * h);
  LinearForward<T>(hidden_a_, batch, head_in, P(hidden_a_w_, h * head_in_size_), P(hidden_a_b_, h),
                   hidden_a);
  Tanh<T>(hidden_a);
  std::span<T> hidden_c = hidden_a;  // shared trunk
  if (!spec_.shared_trunk) {
    hidden_c = buf(ws.hidden_c_, n * h);
    LinearForward<T>(hidden_c_, batch, head_in, P(hidden_c_w_, h * head_in_size_),
                     P(hidden_c_b_, h), hidden_c);
    Tanh<T>(hidden_c);
  }
  // Outputs go to the workspace first: no kernel ever sees the caller's (arbitrarily aligned)
  // memory, so results cannot depend on where it lies.
  std::span<T> out = buf(ws.out_, n * a);
  LinearForward<T>(out_a_, batch, hidden_a, P(out_a_w_, a * h), P(out_a_b_, a), out);
  std::span<T> v = buf(ws.values_, n);
  LinearForward<T>(out_c_, batch, hidden_c, P(out_c_w_, h), P(out_c_b_, 1), v);
  std::copy(out.begin(), out.end(), logits.begin());
  std::copy(v.begin(), v.end(), values.begin());
  ws.batch_ = batch;
}

template <typename T>
void ActorCriticT<T>::Backward(Workspace& ws, std::span<const T> dlogits,
                               std::span<const T> dvalues, std::span<T> grads) const {
  CheckWorkspace(ws);
  MIRA_CHECK(ws.batch_ >= 0, "Backward before any Forward on this workspace");
  const int batch = ws.batch_;
  const size_t n = static_cast<size_t>(batch);
  const size_t a = static_cast<size_t>(spec_.num_actions);
  const size_t h = static_cast<size_t>(spec_.head_hidden);
  MIRA_CHECK(dlogits.size() == n * a, "logits gradient size");
  MIRA_CHECK(dvalues.size() == n, "values gradient size");
  MIRA_CHECK(grads.size() == params_.size(), "parameter gradient size");
  auto buf = [&](size_t offset, size_t count) { return std::span<T>(ws.At(offset), count); };
  auto zeroed = [&](size_t offset, size_t count) {
    std::span<T> s = buf(offset, count);
    std::fill(s.begin(), s.end(), T(0));
    return s;
  };
  const std::span<T> own_grads = zeroed(ws.grads_, params_.size());
  auto grad = [&](int offset, size_t count) { return own_grads.subspan(offset, count); };

  const std::span<const T> input = buf(ws.input_, n * input_size_);
  const std::span<const T> features =
      encoder_.empty() ? input : buf(ws.act_.back(), n * feature_size_);
  const std::span<const T> head_in =
      spec_.use_direction ? buf(ws.cat_, n * head_in_size_) : features;
  // The network's input is discrete: without an encoder nothing needs dL/d(head input).
  const bool need_dhead = !encoder_.empty();
  const std::span<T> dhead = need_dhead ? zeroed(ws.dhead_, n * head_in_size_) : std::span<T>();

  // Heads. The output gradients are copied into the workspace first, as the outputs were.
  const std::span<T> dlog = buf(ws.dout_, n * a);
  const std::span<T> dval = buf(ws.dvalues_, n);
  std::copy(dlogits.begin(), dlogits.end(), dlog.begin());
  std::copy(dvalues.begin(), dvalues.end(), dval.begin());
  const std::span<const T> hidden_a = buf(ws.hidden_a_, n * h);
  const std::span<T> dhidden_a = zeroed(ws.dhidden_a_, n * h);
  LinearBackward<T>(out_a_, batch, hidden_a, P(out_a_w_, a * h), dlog, grad(out_a_w_, a * h),
                    grad(out_a_b_, a), dhidden_a);
  if (spec_.shared_trunk) {
    LinearBackward<T>(out_c_, batch, hidden_a, P(out_c_w_, h), dval, grad(out_c_w_, h),
                      grad(out_c_b_, 1), dhidden_a);
  }
  TanhBackward<T>(hidden_a, dhidden_a);
  LinearBackward<T>(hidden_a_, batch, head_in, P(hidden_a_w_, h * head_in_size_), dhidden_a,
                    grad(hidden_a_w_, h * head_in_size_), grad(hidden_a_b_, h), dhead);
  if (!spec_.shared_trunk) {
    const std::span<const T> hidden_c = buf(ws.hidden_c_, n * h);
    const std::span<T> dhidden_c = zeroed(ws.dhidden_c_, n * h);
    LinearBackward<T>(out_c_, batch, hidden_c, P(out_c_w_, h), dval, grad(out_c_w_, h),
                      grad(out_c_b_, 1), dhidden_c);
    TanhBackward<T>(hidden_c, dhidden_c);
    LinearBackward<T>(hidden_c_, batch, head_in, P(hidden_c_w_, h * head_in_size_), dhidden_c,
                      grad(hidden_c_w_, h * head_in_size_), grad(hidden_c_b_, h), dhead);
  }
  if (need_dhead) BackwardEncoder(ws, dhead, own_grads);
  // One plain add per parameter: the same rounding wherever grads lies in memory.
  for (size_t i = 0; i < grads.size(); ++i) grads[i] += own_grads[i];
}

template <typename T>
void ActorCriticT<T>::BackwardEncoder(Workspace& ws, std::span<T> dhead,
                                      std::span<T> own_grads) const {
  const int batch = ws.batch_;
  const size_t n = static_cast<size_t>(batch);
  auto buf = [&](size_t offset, size_t count) { return std::span<T>(ws.At(offset), count); };
  auto grad = [&](int offset, size_t count) { return own_grads.subspan(offset, count); };
  const std::span<const T> input = buf(ws.input_, n * input_size_);
  T* const grad0 = ws.At(ws.grad0_);
  T* const grad1 = ws.At(ws.grad1_);

  // Direction: only the feature part of the gradient flows on.
  std::span<T> dy = dhead;
  if (spec_.use_direction) {
    dy = buf(ws.grad0_, n * feature_size_);
    std::fill(dy.begin(), dy.end(), T(0));
    ConcatBackward<T>(batch, feature_size_, kNumDirections, dhead, dy, {});
  }

  // Encoder, last layer first; gradients ping-pong between grad0 and grad1.
  bool relu_done = false;  // a ReLU already applied on the pooled map (below)
  for (size_t i = encoder_.size(); i-- > 0;) {
    const Layer& layer = encoder_[i];
    const std::span<const T> x = i == 0 ? input : buf(ws.act_[i - 1], n * layer.in_size);
    const std::span<const T> y = buf(ws.act_[i], n * layer.out_size);
    if (layer.relu && !relu_done) ReluBackward<T>(y, dy);
    relu_done = false;
    if (layer.kind == Layer::Kind::kMaxPool && i > 0 && encoder_[i - 1].relu) {
      // max(relu(a), relu(b)) = relu(max(a, b)), so the ReLU before the pool passes gradient
      // exactly where the pooled value is positive: masking dy on the pooled map is the same
      // as masking dx on the 4x larger map below.
      ReluBackward<T>(y, dy);
      relu_done = true;
    }
    std::span<T> dx;  // the input needs no gradient
    if (i > 0) {
      dx = std::span<T>(dy.data() == grad0 ? grad1 : grad0, n * layer.in_size);
      // The pool's backward assigns; everything else adds.
      if (layer.kind != Layer::Kind::kMaxPool) std::fill(dx.begin(), dx.end(), T(0));
    }
    switch (layer.kind) {
      case Layer::Kind::kConv: {
        const size_t cols = layer.conv.ColsSize(batch);
        Conv2dBackward<T>(layer.conv, batch, x, buf(ws.cols_[i], cols),
                          P(layer.weight, layer.conv.WeightSize()), dy,
                          grad(layer.weight, layer.conv.WeightSize()),
                          grad(layer.bias, layer.conv.out_channels), buf(ws.dcols_, cols), dx);
        break;
      }
      case Layer::Kind::kMaxPool:
        MIRA_CHECK(i > 0, "a max-pool cannot be the first layer");
        MaxPool2dBackwardAssign<T>(layer.pool, batch, x, y, dy, dx);
        break;
      case Layer::Kind::kLinear: {
        const size_t weights = static_cast<size_t>(layer.linear.out) * layer.linear.in;
        LinearBackward<T>(layer.linear, batch, x, P(layer.weight, weights), dy,
                          grad(layer.weight, weights), grad(layer.bias, layer.linear.out), dx);
        break;
      }
    }
    dy = dx;
  }
}

template <typename T>
std::string ActorCriticT<T>::Save() const {
  BlobWriter out(kNetMagic, kNetVersion);
  out.U32(sizeof(T));
  WriteSpec(out, spec_);
  out.U64(params_.size());
  out.Raw(params_.data(), params_.size() * sizeof(T));
  return out.Finish();
}

template <typename T>
void ActorCriticT<T>::Load(std::string_view blob) {
  BlobReader in(blob, kNetMagic, kNetVersion, "network parameters");
  const uint32_t scalar_bytes = in.U32();
  ActorCriticSpec saved = ReadSpec(in);
  saved.init = spec_.init;  // how the saved values once started does not matter now
  if (saved != spec_) {
    in.Fail(fmt::format("saved for the network \"{}\", but this network is \"{}\"",
                        DescribeSpec(saved), DescribeSpec(spec_)));
  }
  const uint64_t count = in.U64();
  if (count != params_.size()) {
    in.Fail(fmt::format("holds {} parameters, this network has {}", count, params_.size()));
  }
  std::vector<T> params(count);
  ReadScalars<T>(in, scalar_bytes, params);
  in.ExpectEnd();
  params_ = std::move(params);
}

template class ActorCriticT<float>;
template class ActorCriticT<double>;

}  // namespace mira::nn
