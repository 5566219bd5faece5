// The replay provider: answers only from the response cache, as the provider it replays once
// answered (the same identity and sample seeds, so the same cache keys); a question the cache
// does not hold is a provider error.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "mira/llm/provider.h"

namespace mira::llm {

class ReplayProvider final : public Provider {
 public:
  // `identity`: the replayed provider's Identity; `run_seed`: the run's seed when the replayed
  // provider derived its sample seeds from it (openai), nullopt when it sends none.
  ReplayProvider(std::string identity, std::optional<uint64_t> run_seed);
  std::string Name() const override { return "replay"; }
  std::string Identity(const ChatRequest&) const override { return identity_; }
  std::optional<uint64_t> SampleSeed(int sample) const override;
  std::optional<ChatResponse> Complete(const ChatRequest&, ProviderError* error) override;

 private:
  std::string identity_;
  std::optional<uint64_t> run_seed_;
};

}  // namespace mira::llm
