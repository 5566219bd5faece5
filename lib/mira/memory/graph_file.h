// The graph file: one JSON document holding a whole memory graph. Offline priors, hand-written
// graphs and training snapshots all use it (format in the README, "Memory graph files").
//
//   {"format": "mira-graph", "version": 1, "env": "doorkey",
//    "episode_clock": 0, "next_id": 3,
//    "goals": [{"id": "g0", "text": "reach the goal", "final": true,
//               "subgoals": ["k0", "k1"]},
//              {"id": "k0", "text": "open the door", "tokens": ["door", "toggle"]}],
//    "segments": [{"id": 1, "zeta": "k0", "level": 7, "source": "offline_llm",
//                  "confidence": 0.9, "r_hat": 0.8, "carrying": "yellow key",
//                  "steps": [[3, 2, 0, "forward"], [4, 2, 0, "toggle"]]}]}
//
// A step is [x, y, dir, action]: the state the action is taken in. "carrying" and "doors" give
// the segment's starting inventory and door states (default: nothing carried, the level's own
// doors); "level" is a level seed or "any"; "r_hat" may be left out, to be estimated from the
// level (segments.h). Counters ("accesses", "last_access", "created"), the clocks they are
// measured on ("episode_clock", "level_clocks": episodes per level seed, "stage_clocks":
// episodes that reached each plan stage) and a snapshot's
// "iteration" and "total_timesteps" are optional.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "mira/memory/graph.h"

namespace mira::memory {

inline constexpr int kGraphFormatVersion = 1;
// r_hat of a segment whose file left it out: estimate it (EstimateRewards in segments.h).
inline constexpr double kRHatUnknown = -1.0;
// SymbolicState::num_doors of a segment start whose file gave no "doors": the level's own.
inline constexpr uint8_t kLevelDoors = env::kLevelDoors;

// Where in training a snapshot was taken (written as "iteration" and "total_timesteps").
struct SnapshotInfo {
  int64_t iteration = -1;  // -1: not a snapshot
  int64_t total_timesteps = -1;
};

struct GraphFile {
  std::string env;  // registry name of the env the graph is for
  Graph graph;
  SnapshotInfo snapshot;  // for snapshots
};

// Parses a graph document. `name` (the file) prefixes every error, which names the node and
// field: "prior.json: segment 4, step 2: unknown action 'jump' (expected left, right, ...)".
// Throws core::RuntimeError.
GraphFile ParseGraph(std::string_view text, const std::string& name);
// Reads and parses a graph file.
GraphFile LoadGraphFile(const std::filesystem::path& path);

// The document for `graph` (stable key order, one line per node).
std::string GraphToJson(const Graph& graph, const std::string& env, const SnapshotInfo& info = {});
// Writes it atomically.
void SaveGraphFile(const std::filesystem::path& path, const Graph& graph, const std::string& env,
                   const SnapshotInfo& info = {});
// The snapshot fields of a graph document (-1 where absent). Throws like ParseGraph.
SnapshotInfo ParseSnapshotInfo(std::string_view text, const std::string& name);

// Which segments GraphToDot draws, and how.
struct DotOptions {
  std::optional<uint64_t> level;  // only segments of this level (and those of any level)
  std::string subgoal;            // only segments serving this goal or subgoal (id or text)
  // Above this many segments (after the filters) they are drawn grouped, one node per
  // (subgoal, level) with counts and ranges, in a grid per subgoal: a run's graph of hundreds
  // of segments in one column rendered 993x32767 px.
  size_t max_segment_nodes = 30;
};
// GraphViz DOT: goals, subgoals (boxes), segments (ellipses labelled with level, source, c, r̂,
// length) or their (subgoal, level) groups, and the edges goal -> subgoal (plan order) and
// (sub)goal -> segment. Throws core::UsageError for a subgoal the graph does not have.
std::string GraphToDot(const Graph& graph, const DotOptions& options = {});
// A readable summary: goals with their plans, counts by source and level, the segments.
std::string GraphSummary(const Graph& graph, const std::string& env);

}  // namespace mira::memory
