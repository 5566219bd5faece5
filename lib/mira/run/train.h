// `mira train`: runs a method on an experiment inside a run folder, writing progress.csv,
// episodes.csv, meta.json and, last, summary.json.
#pragma once

#include <atomic>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mira/core/run_dir.h"
#include "mira/experiment/experiment.h"
#include "mira/methods/method.h"

namespace mira::run {

// The progress.csv columns every method writes, in order (a method may add its own after them).
const std::vector<std::string>& ProgressColumns();
// The episodes.csv columns, in order.
const std::vector<std::string>& EpisodeColumns();

// Receives each iteration as it finishes (the CLI draws the progress line from it).
class ProgressSink {
 public:
  virtual ~ProgressSink() = default;
  virtual void OnIteration(const methods::IterationStats& stats, int64_t total_frames) = 0;
};

struct TrainOptions {
  std::vector<std::string> argv;            // recorded in meta.json
  const std::atomic<bool>* stop = nullptr;  // set (e.g. by SIGINT) to stop after an iteration
  ProgressSink* progress = nullptr;
};

struct TrainOutcome {
  enum class Status { kDone, kAlreadyDone, kInterrupted };
  Status status = Status::kDone;
  methods::IterationStats last;
};

// The policy network blob of a checkpoint file, refusing one from another config (when
// `config_hash` is not empty). Throws core::RuntimeError naming the file.
std::string LoadPolicyBlob(const std::filesystem::path& checkpoint, const std::string& config_hash);
// Where a checkpoint file stands in its run.
struct CheckpointInfo {
  int64_t iterations = 0;
  int64_t total_timesteps = 0;
};
CheckpointInfo ReadCheckpointInfo(const std::filesystem::path& checkpoint);
// The run's other checkpoint (checkpoints/best.ckpt beside a damaged last.ckpt, or last.ckpt
// beside a damaged best.ckpt) when it reads and belongs to `config_hash`: what to suggest when
// `damaged` cannot be read.
struct IntactCheckpoint {
  std::string name;  // "best" or "last"
  std::filesystem::path path;
  CheckpointInfo info;
};
std::optional<IntactCheckpoint> OtherIntactCheckpoint(const std::filesystem::path& run_dir,
                                                      const std::filesystem::path& damaged,
                                                      const std::string& config_hash);

// A level set as meta.json records it ("seeds": {"train_levels": ..., "unseen_levels": ...}):
// {"count": N, "start": S} when the config gave a range ({count, start} or "A-B"), so a million
// training levels take one line instead of 15 MB; else the list of seeds.
nlohmann::json LevelSetJson(const core::LevelSet& levels);
// The seeds of a level set as meta.json records it, in either form (runs before ranges were
// recorded as such listed every seed). Throws core::RuntimeError when it is neither.
std::vector<uint64_t> LevelSeedsFromJson(const nlohmann::json& levels);

// For a run being resumed or already finished: throws core::ConfigError naming the keys whose
// values differ between `experiment` and the run's config.yaml. Nothing for a new run.
void CheckSameConfig(const experiment::Experiment& experiment, const core::RunDir& dir);

// Runs `experiment` in `dir`. A resumed run must have been started with the same config.
// Throws core::ConfigError (config differs from the run's), core::RuntimeError (I/O).
TrainOutcome Train(const experiment::Experiment& experiment, core::RunDir& dir,
                   const TrainOptions& options);

}  // namespace mira::run
