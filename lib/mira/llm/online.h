// Online guidance pieces: the agent's recent partial views in words (the online prompt's
// {{views}}), and a screened plan grafted into the graph as a segment anchored where it was
// asked from. When to ask, and the soft logit injection of "discourage" answers, belong to MIRA
// (methods/mira.cpp).
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "mira/env/env.h"
#include "mira/llm/answer.h"
#include "mira/memory/graph.h"

namespace mira::llm {

// "View 1 of 4:\n<what the agent saw>\n..." for the agent states `states` on `level`, oldest
// first (each state is placed into the level and described with env::DescribeView).
std::string DescribeViews(const env::EnvParams& params, uint64_t level,
                          std::span<const env::SymbolicState> states);

// Offers the plan of a screened online answer to `graph` as online-LLM segments anchored at
// `anchor` on `level` (replayed, impossible steps cut, split by subgoal phase, r̂ estimated),
// with confidence `confidence`. Returns how many segments were offered (0 when nothing of the
// plan can be done from there).
int GraftPlan(const OnlineAnswer& plan, const env::EnvParams& params, uint64_t level,
              const env::SymbolicState& anchor, double confidence, memory::Graph& graph,
              const memory::MaintenanceOptions& maintenance);

}  // namespace mira::llm
