// Response bodies of an OpenAI-compatible chat-completions server. A malformed body is nullopt
// with a reason, never an exception.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz/fuzz_util.h"
#include "mira/llm/openai.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mira::fuzz::Quiet();
  const std::string body = mira::fuzz::Input(data, size);
  std::string why;
  const auto response = mira::llm::ParseChatResponse(body, &why);
  if (!response) {
    if (why.empty()) std::abort();
    return 0;
  }
  if (response->choices.empty()) std::abort();
  for (const mira::llm::Choice& c : response->choices) {
    if (c.tokens.size() != c.logprobs.size()) std::abort();
  }
  return 0;
}
