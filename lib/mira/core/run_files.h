// A run folder and every file and folder in it, named once (docs/architecture.md, "Run folder").
// The run loop, the methods, `mira eval`, `mira graph stats` and `mira report` find them through
// a RunFolder.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace mira::core {

class RunFolder {
 public:
  using Path = std::filesystem::path;

  explicit RunFolder(Path root) : root_(std::move(root)) {}
  const Path& Root() const { return root_; }

  Path Config() const { return root_ / "config.yaml"; }  // the resolved config
  Path Meta() const { return root_ / "meta.json"; }      // marks a mira run
  Path Progress() const { return root_ / "progress.csv"; }
  Path Episodes() const { return root_ / "episodes.csv"; }
  Path Summary() const { return root_ / "summary.json"; }  // written last: done
  Path EvalDir() const { return root_ / "eval"; }
  Path MemoryDir() const { return root_ / "memory"; }
  Path LlmDir() const { return root_ / "llm"; }
  Path CheckpointsDir() const { return root_ / "checkpoints"; }
  Path TensorboardDir() const { return root_ / "tb"; }

  // Every LLM request of the run, one JSON line each.
  Path LlmCalls() const { return LlmDir() / "calls.jsonl"; }
  // The offline prior MIRA asked for before training.
  Path PriorGraph() const { return MemoryDir() / "prior.json"; }
  // The options an hrl run's high-level policy chooses among (its evaluation reads them back).
  Path HrlDir() const { return root_ / "hrl"; }
  Path HrlOptions() const { return HrlDir() / "options.json"; }
  // MIRA's graph snapshot after `iteration` (memory/graph_000123.json).
  Path GraphSnapshot(int64_t iteration) const;
  // checkpoints/<name>.ckpt, `name` "last" or "best".
  Path Checkpoint(const std::string& name) const { return CheckpointsDir() / (name + ".ckpt"); }

 private:
  Path root_;
};

}  // namespace mira::core
