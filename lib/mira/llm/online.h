// Online guidance (paper section 3.2, appendix "Online Grafting and Triggers"): when to ask (the
// trigger), what to show (the agent's recent partial views in words, the online prompt's
// {{views}}), and what a screened answer does: a plan is grafted into the graph as segments
// anchored where it was asked from, a "discourage" answer starts a soft logit injection
// (injection.h). OnlineGuide runs all of it after each of MIRA's batches.
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "mira/env/env.h"
#include "mira/env/minigrid.h"
#include "mira/llm/answer.h"
#include "mira/llm/client.h"
#include "mira/llm/injection.h"
#include "mira/llm/prompts.h"
#include "mira/memory/graph.h"
#include "mira/shaping/utility.h"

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
  int64_t streak = 5;  // N
  int64_t cooldown = 20;
};
struct TriggerState {
  int64_t zero_streak = 0;               // per episode: episodes in a row with zero utility
  int64_t since_query = 0;               // finished episodes since the last question
  std::map<int, int64_t> stage_streaks;  // per stage: stuck episodes in a row, by stage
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

struct OnlineOptions {
  TriggerOptions trigger;
  int64_t budget = 0;        // llm.online_budget: questions over the run, both teachers together
  double min_xi = 0.05;      // llm.online_min_xi: no question once xi is below this
  int views = 4;             // llm.online_views: views shown per question
  double switch_at = 1.0;    // llm.switch_at: progress from which the late teacher is asked
  double penalty = 2.0;      // llm.injection_penalty
  double penalty_cap = 3.0;  // llm.injection_cap
  double xi0 = 0.0;          // xi at the start: the all-envs injection fades with xi / xi0
  memory::Frame frame = memory::Frame::kTarget;  // of grafted segments
  bool has_direction = true;  // the env's agent faces a direction (not FrozenLake)
};

// MIRA's online questions. After each batch, for every episode that ended in it, the trigger
// counts the episode; when a question is due (budget left, xi >= min_xi), the online prompt is
// asked with the views of the stuck stage where its target was in sight (per-stage trigger) or
// the episode's last views. A screened plan is grafted from the last of those views as new nodes
// for that stage; a screened "discourage" answer starts an injection for that situation.
class OnlineGuide {
 public:
  OnlineGuide(const env::EnvParams& params, PromptTemplate prompt, const OnlineOptions& options);

  // The batch `trace` as the shaper split (`runs`) and scored (`u`) it, with this batch's xi and
  // the run's progress in [0, 1]. `first` answers until options.switch_at, `late` (may be null)
  // from then on.
  void AfterBatch(const shaping::AgentTrace& trace, const std::vector<shaping::PhaseRun>& runs,
                  const std::vector<float>& u, double xi, double progress, Client& first,
                  Client* late, memory::Graph& graph, Injection& injection);

  // The trigger's counts and the segments grafted so far (both part of MIRA's checkpoint).
  TriggerState& Trigger() { return trigger_; }
  const TriggerState& Trigger() const { return trigger_; }
  int64_t Grafts() const { return grafts_; }
  void SetGrafts(int64_t grafts) { grafts_ = grafts; }

 private:
  env::EnvParams params_;
  PromptTemplate prompt_;
  OnlineOptions options_;
  TriggerState trigger_;
  int64_t grafts_ = 0;
};

}  // namespace mira::llm
