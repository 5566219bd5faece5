// The PPO actor-critic: an observation encoder, an optional one-hot direction, and tanh actor and
// critic heads, with hand-written batch forward and backward passes over one flat parameter
// vector.
//
// Architecture (the MiniGrid PPO reference of rl-starter-files / torch-ac, plus an RGB encoder
// that turns each 8x8 tile of the 56x56 view into one cell of a 7x7 map):
//   kSymbolicCnn  7x7x3 raw values -> conv 2x2 (3->c0) ReLU -> max-pool 2x2 (6x6 -> 3x3)
//                 -> conv 2x2 (c0->c1) ReLU -> conv 2x2 (c1->c2) ReLU -> flatten (64 by default)
//   kRgbCnn       56x56x3 / 255 -> conv 8x8 stride 8 (3->rgb_tile_channels, one output per
//                 tile) ReLU -> the kSymbolicCnn stack on the 7x7 tile map
//   kOneHotMlp    one-hot state (num_states) -> [Linear ReLU] per mlp_hidden entry
//   features [+ one-hot direction (4)] ->
//     separate trunk: actor Linear(head_hidden) tanh Linear(num_actions),
//                     critic Linear(head_hidden) tanh Linear(1)
//     shared trunk:   Linear(head_hidden) tanh -> Linear(num_actions) and Linear(1)
//
// Initialisation (PPO practice, "Implementation Matters", Engstrom et al. 2020): every weight
// matrix orthogonal (init.h) with gain sqrt(2) for convolutions and hidden ReLU/tanh layers,
// 0.01 for the policy output (a near-uniform first policy) and 1 for the value output; all
// biases zero. Each tensor draws from its own stream DeriveSeed(seed, tensor name), in double,
// so float and double networks built from one seed hold the same values.
//
// Threading: Forward and Backward are const and touch nothing but their Workspace and output
// spans, so threads may share one network with a Workspace each. Everything is single-threaded
// inside (no OpenMP, no Eigen threads) and deterministic for a given batch split.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mira/nn/aligned_buffer.h"
#include "mira/nn/layers.h"

namespace mira::nn {

inline constexpr int kNumDirections = 4;     // MiniGrid agent directions
inline constexpr int kSymbolicSide = 7;      // symbolic view: 7x7 cells
inline constexpr int kSymbolicChannels = 3;  // object, colour, state
inline constexpr int kRgbSide = 56;          // RGB view: 56x56 pixels
inline constexpr int kRgbTile = 8;           // pixels per tile side
inline constexpr int kRgbChannels = 3;

// What network to build; a plain value that configs fill in and blobs echo.
struct ActorCriticSpec {
  enum class Encoder { kSymbolicCnn, kRgbCnn, kOneHotMlp };
  Encoder encoder = Encoder::kSymbolicCnn;
  // Input: kSymbolicCnn: 7x7x3 bytes image[x][y][c] fed as raw values (0..10, like the
  // reference); kRgbCnn: 56x56x3 bytes rgb[row][col][c] scaled by 1/255; kOneHotMlp: one byte,
  // a state index in [0, num_states), one-hot encoded.
  int num_states = 0;                             // kOneHotMlp only (64 for FrozenLake 8x8)
  std::vector<int> conv_channels = {16, 32, 64};  // CNN encoders: 1 to 3 entries
  int rgb_tile_channels = 16;                     // kRgbCnn: channels of the 8x8/8 conv
  std::vector<int> mlp_hidden = {64};             // kOneHotMlp hidden widths (may be empty)
  bool use_direction = true;                      // concatenate the one-hot direction
  int head_hidden = 64;                           // actor and critic hidden width (tanh)
  bool shared_trunk = false;                      // true: one hidden layer shared by both outputs
  int num_actions = 7;
  // How the parameters start (only construction reads it; saved networks load whatever it is):
  // kOrthogonal: orthogonal weights with PPO practice's gains, zero biases (init.h);
  // kTorchAc: the Python MiniGrid reference's (torch-ac): Linear weights with rows of N(0, 1)
  // normalised to unit length and zero biases, convolutions with PyTorch's default
  // U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for weights and biases.
  enum class Init { kOrthogonal, kTorchAc };
  Init init = Init::kOrthogonal;

  bool operator==(const ActorCriticSpec&) const = default;
};

// "symbolic_cnn", "rgb_cnn" or "one_hot_mlp".
const char* EncoderName(ActorCriticSpec::Encoder encoder);

// The encoder EncoderName gives `name`, or nullopt (for config parsing).
std::optional<ActorCriticSpec::Encoder> EncoderFromName(std::string_view name);

// Throws core::ConfigError naming the field when the spec cannot be built.
void ValidateSpec(const ActorCriticSpec& spec);

// The spec with the fields its encoder ignores reset (what Save writes and Load compares).
ActorCriticSpec CanonicalSpec(const ActorCriticSpec& spec);

// One line for logs and error messages, e.g.
// "symbolic_cnn conv=[16,32,64] direction=yes head=64 trunk=separate actions=7".
std::string DescribeSpec(const ActorCriticSpec& spec);

// Where one parameter tensor lives in the flat vector and how it was initialised. Weights are
// stored column-major (input-major, see layers.h): entry (r, c) is at offset + c * rows + r.
struct ParamTensor {
  std::string name;  // "conv1.weight", "actor_out.bias", ...
  int offset = 0;    // first value in Params()
  int rows = 0;      // weights: output units; biases: size
  int cols = 0;      // weights: inputs per unit (kernel*kernel*in_channels for convs); biases: 1
  bool is_bias = false;
  double init_gain = 0.0;  // orthogonal gain (0 for biases, which start at zero)
  int conv_fan_in = 0;     // a convolution's weight or bias: inputs per output (else 0)

  // Values in the tensor.
  int Size() const { return rows * cols; }
};

// The actor-critic on scalar T (float to train, double for finite-difference checks).
template <typename T>
class ActorCriticT {
 public:
  using Scalar = T;  // float or double

  // Per-thread activations and scratch for batches of up to max_batch(): sized once by
  // MakeWorkspace, after which Forward and Backward allocate nothing. Opaque to callers.
  class Workspace {
   public:
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;

    // The largest batch this workspace takes.
    int max_batch() const { return max_batch_; }
    // The batch of the last Forward, or -1 before the first.
    int batch() const { return batch_; }

   private:
    friend class ActorCriticT;
    Workspace() = default;
    T* At(size_t offset) { return storage_.data() + offset; }

    ActorCriticSpec spec_;  // the network it was made for (checked on every call)
    int max_batch_ = 0;
    int batch_ = -1;
    AlignedBuffer<T> storage_;  // one allocation; every buffer starts on a 64-byte boundary
    // Buffer offsets into storage_; per encoder layer, then the fixed ones. grads_ collects
    // the parameter gradient before it is added to the caller's buffer, so the arithmetic
    // never depends on where the caller's memory lies.
    std::vector<size_t> act_, cols_;
    size_t input_ = 0, dir_ = 0, cat_ = 0, hidden_a_ = 0, hidden_c_ = 0, out_ = 0, values_ = 0;
    size_t dout_ = 0, dvalues_ = 0, dhidden_a_ = 0, dhidden_c_ = 0, dhead_ = 0, grad0_ = 0,
           grad1_ = 0;
    size_t grads_ = 0;
    size_t dcols_ = 0;
  };

  // Builds the network of `spec` (ValidateSpec first) with parameters initialised from `seed`.
  ActorCriticT(const ActorCriticSpec& spec, uint64_t seed);

  // The canonical spec (CanonicalSpec: fields the encoder ignores are reset).
  const ActorCriticSpec& spec() const { return spec_; }
  // Values in the flat parameter vector.
  int NumParams() const { return static_cast<int>(params_.size()); }
  // The flat parameter vector (the optimiser updates it in place).
  std::span<T> Params() { return params_; }
  std::span<const T> Params() const { return params_; }
  // Name, place and initialisation of every tensor in Params(), in storage order.
  const std::vector<ParamTensor>& ParamTensors() const { return tensors_; }
  // Bytes of one observation: 147 (symbolic), 9408 (RGB) or 1 (state index).
  int ObsBytes() const;
  // Floating-point operations of one sample's forward pass: 2 per multiply-add of every
  // convolution, linear layer and head (activations and pooling, a few percent, left out). A
  // backward pass costs about twice this (the input's and the weights' gradients).
  double ForwardFlops() const;
  // Logits per sample.
  int NumActions() const { return spec_.num_actions; }
  // Encoder output size per sample, before the direction is appended.
  int FeatureSize() const { return feature_size_; }

  // A workspace for batches of up to max_batch samples.
  std::unique_ptr<Workspace> MakeWorkspace(int max_batch) const;

  // Batch forward: obs holds batch * ObsBytes() bytes, dirs batch directions in [0, 4) (ignored,
  // and may be empty, without use_direction). Writes logits [batch * NumActions()] and values
  // [batch], and keeps in ws what Backward needs.
  void Forward(std::span<const uint8_t> obs, std::span<const int> dirs, int batch, Workspace& ws,
               std::span<T> logits, std::span<T> values) const;

  // Given dL/dlogits [batch * NumActions()] and dL/dvalues [batch] for the last Forward on ws,
  // ADDS dL/dparams into grads (NumParams() values). May be called more than once per Forward.
  void Backward(Workspace& ws, std::span<const T> dlogits, std::span<const T> dvalues,
                std::span<T> grads) const;

  // The parameters as a versioned binary blob that echoes the (canonical) spec.
  std::string Save() const;
  // Restores a Save() blob. Throws core::RuntimeError (and changes nothing) when the blob is
  // corrupt or was saved for another spec, naming both specs. A blob saved from the other
  // scalar type is converted.
  void Load(std::string_view blob);

 private:
  // One encoder stage; weight/bias are offsets into params_ (-1 for the pool).
  struct Layer {
    enum class Kind { kConv, kMaxPool, kLinear };
    Kind kind = Kind::kConv;
    Conv2dShape conv;
    MaxPool2dShape pool;
    LinearShape linear;
    bool relu = false;  // followed by ReLU (applied in place on the output)
    int in_size = 0;    // values per sample
    int out_size = 0;
    int weight = -1;
    int bias = -1;
  };

  // Appends a weight tensor and its bias to the layout; returns the weight's offset.
  int AddTensors(const std::string& name, int rows, int cols, double gain, bool conv = false);
  void AddTensor(const std::string& name, int rows, int cols, bool is_bias, double gain);
  void InitParams(uint64_t seed);
  void CheckWorkspace(const Workspace& ws) const;
  // The encoder part of Backward, from dL/d(head input) in dhead.
  void BackwardEncoder(Workspace& ws, std::span<T> dhead, std::span<T> own_grads) const;
  std::span<const T> P(int offset, size_t size) const {
    return std::span<const T>(params_).subspan(offset, size);
  }

  ActorCriticSpec spec_;
  std::vector<Layer> encoder_;
  int input_size_ = 0;    // per-sample values entering the encoder
  int feature_size_ = 0;  // per-sample encoder output
  int head_in_size_ = 0;  // features plus the direction
  // Heads: hidden_a_ is the actor's hidden layer (the shared trunk when spec_.shared_trunk, and
  // hidden_c_ is then unused), hidden_c_ the critic's; out_a_ gives the logits, out_c_ the value.
  LinearShape hidden_a_, hidden_c_, out_a_, out_c_;
  int hidden_a_w_ = 0, hidden_a_b_ = 0, hidden_c_w_ = 0, hidden_c_b_ = 0;
  int out_a_w_ = 0, out_a_b_ = 0, out_c_w_ = 0, out_c_b_ = 0;
  std::vector<ParamTensor> tensors_;
  std::vector<T> params_;
};

// The network used for training.
using ActorCritic = ActorCriticT<float>;

}  // namespace mira::nn
