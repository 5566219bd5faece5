#include "mira/llm/replay.h"

#include <utility>

#include "mira/llm/openai.h"

namespace mira::llm {

ReplayProvider::ReplayProvider(std::string identity, std::optional<uint64_t> run_seed)
    : identity_(std::move(identity)), run_seed_(run_seed) {}

std::optional<uint64_t> ReplayProvider::SampleSeed(int sample) const {
  if (!run_seed_) return std::nullopt;
  return RunSampleSeed(*run_seed_, sample);
}

std::optional<ChatResponse> ReplayProvider::Complete(const ChatRequest&, ProviderError* error) {
  error->message = "not in the cache (replay provider)";
  return std::nullopt;
}

}  // namespace mira::llm
