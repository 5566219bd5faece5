// Online guidance pieces: the agent's recent partial views in words (the online prompt's
// {{views}}), and a screened plan grafted into the graph as a segment anchored where it was
// asked from. When to ask, and the soft logit injection of "discourage" answers, belong to MIRA
// (methods/mira.cpp).
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "mira/env/env.h"
#include "mira/env/minigrid.h"
#include "mira/llm/answer.h"
#include "mira/memory/graph.h"

namespace mira::llm {

// "View 1 of 4:\n<what the agent saw>\n..." for the agent states `states` on `level`, oldest
// first (each state is placed into the level and described with env::DescribeView).
std::string DescribeViews(const env::EnvParams& params, uint64_t level,
                          std::span<const env::SymbolicState> states);

// The online trigger (paper appendix "Online Grafting and Triggers": "if the computed utility U
// is entirely zero for N consecutive episodes, the agent triggers an online LLM query").
//  per stage (default): the agent is stuck in a plan stage when N consecutive failed episodes
//    ended in that stage with zero utility on that stage's steps; the question is about that
//    stage, whatever the other stages' utility (with memory that guides every level, some stage
//    nearly always has utility, so "zero everywhere" would never fire).
//  per episode: N consecutive finished episodes with zero utility on every step.
// Either way, questions are at least `cooldown` finished episodes apart.
struct TriggerOptions {
  bool per_stage = true;
  int64_t streak = 5;    // N
  int64_t cooldown = 20;
};
struct TriggerState {
  int64_t zero_streak = 0;                // per episode: episodes in a row with zero utility
  int64_t since_query = 0;                // finished episodes since the last question
  std::map<int, int64_t> stage_streaks;   // per stage: stuck episodes in a row, by stage
};
// One finished episode, as the trigger sees it.
struct EpisodeSummary {
  bool success = false;
  int last_stage = 0;         // the plan stage it ended in
  bool stage_zero = false;    // U = 0 on every step of its last stage run
  bool episode_zero = false;  // U = 0 on every step
};
// Counts the episode; true when a question is due now (and `may_ask`: budget left, xi high
// enough), in which case the counts it answers are reset.
bool TriggerOnEpisode(TriggerState& state, const TriggerOptions& options, const EpisodeSummary& e,
                      bool may_ask);

// True when `target` lies in the 7x7 view of an agent at `s` (the cells MiniGrid shows: up to 6
// ahead and 3 to either side; walls that hide it are not considered). FrozenLake: always true.
bool TargetInView(const env::SymbolicState& s, env::Pos target, bool has_direction);
// The indices (ascending) of the last `max_views` states among `states` (of one stage run, with
// that stage's `target`) where the target was in view; the last `max_views` states when it
// never was.
std::vector<int> ViewsOfTarget(std::span<const env::SymbolicState> states, env::Pos target,
                               bool has_direction, int max_views);

// Grafts the plan of a screened online answer into `graph` as new online-LLM segments that start
// at `start` on `level` (replayed, impossible steps cut, split by subgoal phase, r̂ estimated),
// with confidence `confidence`. Each piece becomes a node of its own (a graft answers a phase the
// graph could not guide, so it does not compete with a segment already there); with
// `frame` kTarget the pieces are stored relative to their phase's target, so they guide that
// phase on every level. Returns how many segments were added (0 when nothing of the plan can be
// done from there).
int GraftPlan(const OnlineAnswer& plan, const env::EnvParams& params, uint64_t level,
              const env::SymbolicState& start, double confidence, memory::Graph& graph,
              memory::Frame frame);

}  // namespace mira::llm
