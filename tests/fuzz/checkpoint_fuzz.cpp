// Checkpoints: the checkpoint container file (read as `mira eval` and --resume read it) and the
// blobs inside it (network parameters, Adam state), on core::BlobReader. Every blob ends in a
// checksum a fuzzer cannot forge, so the first input byte chooses what the rest is and the
// harness seals it (magic tag + rest + checksum); one choice passes the bytes unsealed, to
// reach the tag and checksum checks themselves. A bad blob throws core::RuntimeError.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz/fuzz_util.h"
#include "mira/core/error.h"
#include "mira/core/rng.h"
#include "mira/nn/actor_critic.h"
#include "mira/nn/optim.h"
#include "mira/run/train.h"

namespace {

using namespace mira;

// `magic` + `body` + the FNV-1a checksum BlobWriter::Finish appends.
std::string Seal(std::string_view magic, std::string_view body) {
  std::string blob(magic);
  blob += body;
  const uint64_t sum = core::HashName(blob);
  blob.append(reinterpret_cast<const char*>(&sum), sizeof sum);
  return blob;
}

// The policy network of the corpus checkpoints (PPO on FrozenLake 4x4 with 4-unit layers).
nn::ActorCritic SmallNetwork() {
  nn::ActorCriticSpec spec;
  spec.encoder = nn::ActorCriticSpec::Encoder::kOneHotMlp;
  spec.num_states = 16;
  spec.conv_channels = {};
  spec.rgb_tile_channels = 0;
  spec.mlp_hidden = {4};
  spec.use_direction = false;
  spec.head_hidden = 4;
  spec.num_actions = 4;
  return nn::ActorCritic(spec, 1);
}
constexpr int kSmallNetworkParams = 133;

void LoadNetwork(std::string_view blob) {
  nn::ActorCritic net = SmallNetwork();
  try {
    net.Load(blob);
  } catch (const core::RuntimeError&) {
  }
}

void LoadCheckpoint(std::string_view blob) {
  static const std::filesystem::path path = fuzz::Scratch() / "checkpoints" / "last.ckpt";
  fuzz::WriteScratchFile(path, blob);
  try {
    (void)run::ReadCheckpointInfo(path);
  } catch (const core::RuntimeError&) {
  }
  try {
    LoadNetwork(run::LoadPolicyBlob(path, ""));
  } catch (const core::RuntimeError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fuzz::Quiet();
  if (size == 0) return 0;
  const std::string_view rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 4) {
    case 0: LoadCheckpoint(Seal("miraCKP1", rest)); break;
    case 1: LoadNetwork(Seal("mira.net", rest)); break;
    case 2: {
      nn::Adam adam(kSmallNetworkParams);
      try {
        adam.Load(Seal("mira.adm", rest));
      } catch (const core::RuntimeError&) {
      }
      break;
    }
    default: LoadCheckpoint(rest); break;
  }
  return 0;
}
