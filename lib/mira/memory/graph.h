// MIRA's memory graph (paper section 3.1, appendix "Memory Graph Construction Details"):
//   G = { ((o, a)_τj, ζj, r̂j)_cj }_j  ∪  { κ_l }_l  ∪  { g▷ }
// final goals g▷ with their ordered subgoals κ (shared between goals where the text is the same),
// and trajectory segments τj, each serving one (sub)goal ζj with an estimated subgoal reward r̂j
// and a confidence cj. Segments belong to one level (a level seed) or to any level.
//
// The graph stores symbolic states only (cell, direction, carried object, doors), never pixels,
// so one graph serves every observation mode. Maintenance follows the paper's
// Evolving-Memory-Graph algorithm (Offer, Prune); see graph.cpp.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "mira/env/env.h"
#include "mira/memory/tokens.h"

namespace mira::memory {

// Where a segment came from.
enum class Source : uint8_t { kOfflineLlm, kOnlineLlm, kAgent };
// "offline_llm", "online_llm", "agent".
const char* SourceName(Source s);
// The inverse; nullopt for an unknown name.
std::optional<Source> ParseSource(const std::string& name);

// Where a segment's cells are measured from.
//  kLevel   the level's own cells: the segment applies on its level (or, with no level, on any).
//  kTarget  cells relative to the target of the plan stage `anchor` (the key, a door, the goal):
//           (x, y) = agent cell - target cell, direction and action as they were. The segment
//           applies on every level whose plan has that stage, wherever its target lies there;
//           `level` then only says which level it was recorded on (its bucket in Offer).
enum class Frame : uint8_t { kLevel, kTarget };
// "level", "target".
const char* FrameName(Frame f);
// The inverse; nullopt for an unknown name.
std::optional<Frame> ParseFrame(const std::string& name);

// One (state, action) pair of a segment: the state the action was taken in.
struct Step {
  env::SymbolicState state;
  int action = 0;
  bool operator==(const Step&) const = default;
};

// A subgoal κ, or a final goal g▷ (which also lists its subgoals, in order).
struct GoalNode {
  std::string id;       // "g0", "k3": unique among goals and subgoals
  std::string text;     // as the LLM (or the env's plan) wrote it
  TokenSet tokens = 0;  // entity / colour / phase tokens, parsed from the text unless given
  bool final_goal = false;
  std::vector<std::string> subgoals;  // final goals only: ids of subgoals, in plan order
};

// A trajectory segment node.
struct Segment {
  uint64_t id = 0;
  std::string zeta;               // id of the goal or subgoal it serves
  std::optional<uint64_t> level;  // the level seed it belongs to; nullopt = any level
  Frame frame = Frame::kLevel;    // how its cells are measured (kTarget: from `anchor`'s target)
  int anchor = -1;                // kTarget: the plan stage whose target the cells are from
  std::vector<Step> steps;        // at least one
  double r_hat = 0.0;             // estimated subgoal reward, [0, 1]
  double confidence = 1.0;        // c, [0, 1]
  Source source = Source::kAgent;
  int64_t accesses = 0;      // times it contributed to the utility
  int64_t last_access = -1;  // its clock (Graph::ClockFor) at its last contribution
  int64_t created = 0;       // its clock when it entered the graph
};

// Settings of the maintenance algorithm.
struct MaintenanceOptions {
  int64_t prune_window = 100;  // W: episodes without a contribution before a segment goes
  double delta_c = 0.1;        // Δc: confidence gained when an agent segment re-validates a node
  int64_t max_nodes = 0;       // cap on segments (lowest c·r̂ evicted first); 0 = none
};

// What one Offer did.
enum class OfferResult { kAdded, kReplaced, kValidated, kKept };

// Counters since the run began (the memory/* columns of progress.csv).
struct GraphCounters {
  int64_t added = 0;
  int64_t replaced = 0;
  int64_t validated = 0;
  int64_t pruned = 0;
};

class Graph {
 public:
  // Goals and subgoals. Adding one whose id exists replaces its text and tokens.
  void AddGoal(GoalNode node);
  const GoalNode* FindGoal(const std::string& id) const;
  // The subgoal (or goal) whose token set equals `tokens`, or nullptr.
  const GoalNode* FindGoalByTokens(TokenSet tokens) const;
  // The id of a subgoal node with `text` (tokens parsed from it), creating "k<n>" if none has
  // the same tokens.
  std::string EnsureSubgoal(const std::string& text);
  // The same for an env subgoal, by its tokens (SubgoalTokenSet); a new node gets its text
  // (SubgoalText).
  std::string EnsureSubgoal(const env::Subgoal& subgoal);
  const std::vector<GoalNode>& Goals() const { return goals_; }
  // True when `zeta` names a final goal.
  bool IsFinalGoal(const std::string& zeta) const;

  // Segments.
  const std::vector<Segment>& Segments() const { return segments_; }
  const Segment* FindSegment(uint64_t id) const;
  // Inserts `s` as is (id assigned when 0). For files and tests; training uses Offer.
  void Insert(Segment s);

  // The Evolving-Memory-Graph algorithm for one candidate (already screened, if from an online
  // LLM): with no segment for (level, ζ) the candidate is added; else the best one (highest r̂)
  // is replaced when the candidate's r̂ beats it (taking the candidate's confidence), and an
  // agent candidate that `revalidates` it raises its confidence by Δc (capped at 1).
  OfferResult Offer(Segment candidate, bool revalidates, const MaintenanceOptions& options);
  // Adds `s` as a new node with a fresh access record (a new id; counted as added), whatever
  // the graph holds for its (level, ζ): online grafts.
  void AddNode(Segment s);
  // The best segment (highest r̂) for (level, ζ), or nullptr.
  const Segment* Best(std::optional<uint64_t> level, const std::string& zeta) const;

  // Records that segment `id` contributed to the utility now.
  void Touch(uint64_t id);
  // Episode clocks: a segment's inactivity window counts the episodes in which it could have
  // been used. Level-frame nodes are chosen by level, so such a segment counts the episodes
  // played on its own level; segments of any level count every episode; target-frame segments
  // apply on every level but only once an episode reaches their plan stage, so they count the
  // episodes that reached it (TargetClock::kStage), or every episode (kEpisode, the earlier
  // rule, under which a prior segment for a stage the agent does not reach yet, say opening
  // the door, was pruned after 100 episodes, long before it could guide).
  // `stage_reached` is the highest plan stage the episode reached (-1: none known).
  void CountEpisode(uint64_t level, int stage_reached = -1);
  int64_t EpisodeClock() const { return episode_clock_; }
  int64_t LevelClock(uint64_t level) const;
  // Episodes that reached plan stage `stage`.
  int64_t StageClock(int stage) const;
  // The clock `s` is measured on.
  int64_t ClockFor(const Segment& s) const;
  const std::map<uint64_t, int64_t>& LevelClocks() const { return level_clocks_; }
  const std::map<int, int64_t>& StageClocks() const { return stage_clocks_; }
  void SetClocks(int64_t episode_clock, std::map<uint64_t, int64_t> level_clocks,
                 std::map<int, int64_t> stage_clocks = {});
  enum class TargetClock : uint8_t { kStage, kEpisode };
  // How target-frame segments are timed (a setting, not part of a graph file).
  void SetTargetClock(TargetClock c) { target_clock_ = c; }
  TargetClock GetTargetClock() const { return target_clock_; }
  // Removes segments neither touched nor created within the last W episodes of their clock,
  // except those serving a final goal; then evicts the lowest c·r̂ (final-goal segments last)
  // down to max_nodes. Returns how many went.
  int64_t Prune(const MaintenanceOptions& options);

  GraphCounters& Counters() { return counters_; }
  const GraphCounters& Counters() const { return counters_; }
  uint64_t NextId() const { return next_id_; }
  void SetNextId(uint64_t id) { next_id_ = id; }

  // Level-frame segments usable on `level`: those of that level, then those of any level (ids
  // ascending). Target-frame segments are not listed: they apply wherever their stage does.
  std::vector<const Segment*> ForLevel(uint64_t level) const;

 private:
  // The node with `tokens`, or a new one "k<n>" with `text` and `tokens`.
  std::string EnsureSubgoalNode(const std::string& text, TokenSet tokens);
  std::vector<GoalNode> goals_;
  std::vector<Segment> segments_;  // ids ascending
  uint64_t next_id_ = 1;
  int64_t episode_clock_ = 0;
  std::map<uint64_t, int64_t> level_clocks_;
  std::map<int, int64_t> stage_clocks_;
  TargetClock target_clock_ = TargetClock::kStage;
  GraphCounters counters_;
};

}  // namespace mira::memory
