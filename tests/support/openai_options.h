// OpenAI-provider settings for tests against a loopback server: no key, short backoffs and
// timeouts, so a retry or a hang costs milliseconds.
#pragma once

#include <string>

#include "mira/llm/openai.h"

namespace mira::test {

inline llm::OpenAiOptions FastOpenAiOptions(const std::string& base_url) {
  llm::OpenAiOptions o;
  o.base_url = base_url;
  o.api_key_env = "MIRA_TEST_NO_SUCH_KEY";
  o.backoff_base_s = 0.01;
  o.backoff_max_s = 0.02;
  o.total_timeout_s = 2.0;
  o.connect_timeout_s = 1.0;
  o.max_retries = 3;
  return o;
}

}  // namespace mira::test
