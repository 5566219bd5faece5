// `mira llm probe`: what an OpenAI-compatible server can do for a config, found by asking it a
// few small questions (one word, eight random digits) before a run spends its budget there.
//
// Each capability gets a row: reachable, the model served, the token-limit field it takes, the
// temperature, token log-probabilities, `n`, `seed`, latency and tokens per second, and the
// screening mira will use with it. A row that is not `ok` means the server cannot serve the
// config as set (nothing answers, the key or model is refused, llm.logprobs on without
// log-probabilities, a token-limit field it refuses); warnings say where a run would work but
// differently from what the config suggests (a refused temperature, identical samples under
// agreement screening).
#pragma once

#include <string>
#include <vector>

#include "mira/llm/client.h"
#include "mira/llm/openai.h"

namespace mira::llm {

struct ProbeRow {
  std::string capability;  // "reachable", "model", "token limit", ...
  std::string result;      // what the server did
  bool ok = true;          // false: the config as set cannot be served
  std::string warning;     // a run works, but not as the config suggests
};

struct ProbeReport {
  std::vector<ProbeRow> rows;
  bool Servable() const;  // every row ok
};

// Asks the server of `options` (its retries cut to one: a probe should answer in seconds) with
// the client settings of a run (model, temperature, log-probs, screening).
ProbeReport ProbeServer(OpenAiOptions options, const ClientOptions& settings);

// A markdown table of the rows, then the warnings and a verdict line.
std::string FormatProbe(const ProbeReport& report, const std::string& base_url);

}  // namespace mira::llm
