// Every file and folder of a run folder, named once (docs/architecture.md, "Run folder"). The run
// loop, the methods, `mira eval`, `mira graph stats` and `mira report` find them through these.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace mira::core::run_files {

using Path = std::filesystem::path;

inline Path Config(const Path& run) { return run / "config.yaml"; }  // the resolved config
inline Path Meta(const Path& run) { return run / "meta.json"; }      // marks a mira run
inline Path Progress(const Path& run) { return run / "progress.csv"; }
inline Path Episodes(const Path& run) { return run / "episodes.csv"; }
inline Path Summary(const Path& run) { return run / "summary.json"; }  // written last: done
inline Path EvalDir(const Path& run) { return run / "eval"; }
inline Path MemoryDir(const Path& run) { return run / "memory"; }
inline Path LlmDir(const Path& run) { return run / "llm"; }
inline Path CheckpointsDir(const Path& run) { return run / "checkpoints"; }
inline Path TensorboardDir(const Path& run) { return run / "tb"; }

// Every LLM request of the run, one JSON line each.
inline Path LlmCalls(const Path& run) { return LlmDir(run) / "calls.jsonl"; }
// The offline prior MIRA asked for before training.
inline Path PriorGraph(const Path& run) { return MemoryDir(run) / "prior.json"; }
// The options an hrl run's high-level policy chooses among (its evaluation reads them back).
inline Path HrlDir(const Path& run) { return run / "hrl"; }
inline Path HrlOptions(const Path& run) { return HrlDir(run) / "options.json"; }
// MIRA's graph snapshot after `iteration` (memory/graph_000123.json).
Path GraphSnapshot(const Path& run, int64_t iteration);
// checkpoints/<name>.ckpt, `name` "last" or "best".
inline Path Checkpoint(const Path& run, const std::string& name) {
  return CheckpointsDir(run) / (name + ".ckpt");
}

}  // namespace mira::core::run_files
