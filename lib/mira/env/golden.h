// Replays recorded reference episodes (format: tests/data/golden/README.md) through our
// simulators and reports every field that differs.
#pragma once

#include <string>
#include <vector>

namespace mira::env {

inline constexpr int kMaxReportedMismatches = 20;  // first_mismatches keeps at most this many

// One field of one step that differs from the recording.
struct Mismatch {
  int episode_index = 0;   // 0-based line of the episode among the file's episodes
  std::string episode_id;  // the record's episode_id
  int step = 0;            // 1-based step (the record's t); 0 = the initial state / reset
  std::string field;       // e.g. "reward", "image[3][5]", "grid_changes", "rgb"
  std::string expected;
  std::string got;
};

// The outcome of replaying one golden file.
struct ReplayReport {
  std::string file;
  std::string kind;  // "minigrid", "frozenlake", "frozenlake-table", "tiles" or "manifest"
  int passed = 0;    // episodes (tables, tiles) that matched in every field
  int failed = 0;
  int steps = 0;                           // steps replayed
  int rgb_frames = 0;                      // RGB agent-view frames compared
  std::vector<Mismatch> first_mismatches;  // the first mismatch of each failed episode, capped
};

// Replays every record of `path`, which may hold MiniGrid/BabyAI episodes (initial state loaded
// exactly, every action applied, every recorded field compared: image, direction, reward with ==,
// terminated, truncated, agent_pos, agent_dir, carrying, step_count, grid_changes, rgb, the
// initial ascii picture and final_grid), FrozenLake episodes, the FrozenLake transition tables
// (FrozenLake-v1-8x8-P.json), the renderer's tiles (tiles-8px.json; compared through
// RenderTile) or the folder's MANIFEST.json (every listed file's size and SHA-256).
// Slippery FrozenLake outcomes depend on Gymnasium's RNG, so there each recorded transition
// (prob, next state, reward, terminated) must be an entry of P[state][action] of the reference
// table (FrozenLake-v1-8x8-P.json beside the file when present, else our own table, which the
// tests prove equal to it), truncation must fall on the step limit, and the replay continues
// from the recorded next state. Throws core::RuntimeError naming the file (and line) when the
// file cannot be read or a record is malformed.
ReplayReport ReplayGoldenFile(const std::string& path);

}  // namespace mira::env
