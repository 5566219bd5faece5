// Offline guidance: the offline prompt rendered for each queried level (the level in words),
// asked through the client, screened, and turned into goal, subgoal and segment nodes of a
// prior graph. Segments are replayed on their level: a start the level cannot have drops the
// segment, and the first impossible step (a move into a wall, a pickup of nothing, a toggle
// that changes nothing, a step into lava) cuts it there.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "mira/env/env.h"
#include "mira/llm/answer.h"
#include "mira/llm/client.h"
#include "mira/llm/prompts.h"
#include "mira/memory/graph.h"

namespace mira::llm {

struct OfflineReport {
  int queries = 0;
  int accepted = 0;
  int segments = 0;          // segments that entered the graph (before phase splitting)
  int segments_dropped = 0;  // starts the level cannot have
  int steps_cut = 0;         // steps removed after an impossible one
};

// The steps of a suggested segment replayed on `level` from `start` (doors: the start's, or the
// level's with one the start stands in opened, when `doors_given` is false): empty when the
// level cannot have that start; cut at the first impossible step (counted in `cut`).
std::vector<memory::Step> ReplaySuggestion(const env::EnvParams& params, uint64_t level,
                                           env::SymbolicState start, bool doors_given,
                                           const std::vector<int>& actions, int* cut);

// Converts one screened answer for `level` into nodes of `graph` (with confidence c);
// counts into `report`.
void AddAnswerToGraph(const OfflineAnswer& answer, const env::EnvParams& params, uint64_t level,
                      double confidence, memory::Graph& graph, OfflineReport& report);

// The offline prompt asked for the level `env` is on (rendered from its current state, the
// level in words) and the answer screened: the parsed answer and its confidence in [0, 1], or
// nullopt when it was screened out (logged with `level`).
struct OfflineReply {
  OfflineAnswer answer;
  double confidence = 0.0;
};
std::optional<OfflineReply> AskOffline(const env::Env& env, uint64_t level,
                                       const PromptTemplate& prompt, Client& client);

// Asks the offline prompt for each of `levels` and builds the prior graph (ready for training:
// phases split, r̂ estimated).
memory::Graph BuildOfflinePrior(const env::EnvParams& params, const std::vector<uint64_t>& levels,
                                const PromptTemplate& prompt, Client& client,
                                OfflineReport* report);

}  // namespace mira::llm
