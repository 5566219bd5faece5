// The llm/* progress.csv columns, the same in every method that asks an LLM (MIRA and the LLM
// baselines), and the client counters behind them in a checkpoint.
#pragma once

#include <string>
#include <vector>

#include "mira/core/blob.h"
#include "mira/llm/client.h"

namespace mira::methods {

// The llm/* columns, the same in every method: questions asked (a cache hit still counts),
// completions obtained, completions the cache answered, questions screened out, provider
// errors, tokens.
const std::vector<std::string>& LlmColumns();
// Appends the values of LlmColumns() to `extra`.
void AppendLlmColumns(const llm::ClientCounters& c, std::vector<double>& extra);
// Adds every counter of `from` to `to` (the latencies aside).
void AddCounters(llm::ClientCounters& to, const llm::ClientCounters& from);
// The counters in a checkpoint blob (LlmColumns() order), and back.
void SaveCounters(const llm::ClientCounters& c, core::BlobWriter& w);
llm::ClientCounters LoadCounters(core::BlobReader& in);

}  // namespace mira::methods
