#include "mira/methods/train.h"

#include <deque>
#include <nlohmann/json.hpp>
#include <sstream>

#include "mira/core/check.h"
#include "mira/core/csv.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/rng.h"
#include "mira/core/sys.h"
#include "mira/core/version.h"
#include "mira/env/vec_env.h"

namespace mira::methods {
namespace fs = std::filesystem;
using nlohmann::json;

const std::vector<std::string>& ProgressColumns() {
  static const std::vector<std::string> columns = {"time/total_timesteps",
                                                   "time/iterations",
                                                   "time/episodes",
                                                   "time/time_elapsed",
                                                   "time/fps",
                                                   "rollout/ep_rew_mean",
                                                   "rollout/ep_len_mean",
                                                   "rollout/success_rate",
                                                   "train/approx_kl",
                                                   "train/clip_fraction",
                                                   "train/entropy_loss",
                                                   "train/explained_variance",
                                                   "train/policy_gradient_loss",
                                                   "train/value_loss",
                                                   "train/loss",
                                                   "train/learning_rate",
                                                   "train/grad_norm"};
  return columns;
}

const std::vector<std::string>& EpisodeColumns() {
  static const std::vector<std::string> columns = {
      "episode", "time/total_timesteps", "time/iterations", "env", "level", "return", "length",
      "success", "terminated",           "truncated"};
  return columns;
}

namespace {

std::vector<std::string> ProgressRow(const IterationStats& s) {
  using core::CsvCell;
  return {CsvCell(s.total_timesteps),      CsvCell(s.iterations),   CsvCell(s.episodes),
          CsvCell(s.time_elapsed),         CsvCell(s.fps),          CsvCell(s.ep_rew_mean),
          CsvCell(s.ep_len_mean),          CsvCell(s.success_rate), CsvCell(s.approx_kl),
          CsvCell(s.clip_fraction),        CsvCell(s.entropy_loss), CsvCell(s.explained_variance),
          CsvCell(s.policy_gradient_loss), CsvCell(s.value_loss),   CsvCell(s.loss),
          CsvCell(s.learning_rate),        CsvCell(s.grad_norm)};
}

// One finished episode, as episodes.csv records it.
struct EpisodeRecord {
  int env_index = 0;
  uint64_t level = 0;
  double episode_return = 0.0;
  int length = 0;
  bool success = false;
  bool terminated = false;
  bool truncated = false;
};

// Rolling means over the last `window` finished episodes (Stable-Baselines3's ep_info_buffer).
class EpisodeWindow {
 public:
  explicit EpisodeWindow(size_t window) : window_(window) {}
  void Add(const EpisodeRecord& e) {
    records_.push_back(e);
    if (records_.size() > window_) records_.pop_front();
  }
  void Fill(IterationStats& s) const {
    if (records_.empty()) return;
    double r = 0, l = 0, w = 0;
    for (const auto& e : records_) {
      r += e.episode_return;
      l += e.length;
      w += e.success ? 1.0 : 0.0;
    }
    const double n = static_cast<double>(records_.size());
    s.ep_rew_mean = r / n;
    s.ep_len_mean = l / n;
    s.success_rate = w / n;
  }

 private:
  size_t window_;
  std::deque<EpisodeRecord> records_;
};

// A method: collects one iteration's frames (and learns from them, where it learns).
class Method {
 public:
  virtual ~Method() = default;
  // Runs one iteration of at least `frames` environment steps; appends finished episodes and
  // fills the train/* fields it has. Returns the steps taken.
  virtual int64_t Iterate(int64_t frames, std::vector<EpisodeRecord>& finished,
                          IterationStats& stats) = 0;
};

// Uniform random actions over the VecEnv.
class RandomPolicy final : public Method {
 public:
  explicit RandomPolicy(const Experiment& x)
      : envs_(x.env, x.obs, static_cast<int>(x.config.Int("env.num_envs")), x.train_levels,
              core::DeriveSeed(x.seed, "levels")),
        rng_(core::DeriveSeed(x.seed, "policy")),
        actions_(envs_.NumEnvs()) {
    envs_.ResetAll();
  }

  int64_t Iterate(int64_t frames, std::vector<EpisodeRecord>& finished, IterationStats&) override {
    const int n = envs_.NumEnvs();
    const int num_actions = envs_.NumActions();
    int64_t steps = 0;
    while (steps < frames) {
      for (int i = 0; i < n; ++i) actions_[i] = static_cast<int>(rng_.UniformInt(0, num_actions));
      envs_.Step(actions_);
      steps += n;
      const auto ends = envs_.Ends();
      for (int i = 0; i < n; ++i) {
        const env::EpisodeEnd& e = ends[i];
        if (!e.finished) continue;
        finished.push_back({i, e.level_seed, e.episode_return, e.length,
                            e.terminated && e.episode_return > 0.0, e.terminated, e.truncated});
      }
    }
    return steps;
  }

 private:
  env::VecEnv envs_;
  core::Rng rng_;
  std::vector<int> actions_;
};

std::unique_ptr<Method> MakeMethod(const Experiment& x) {
  if (x.method == "random") return std::make_unique<RandomPolicy>(x);
  MIRA_CHECK(false, "method '" + x.method + "' passed the schema but has no implementation");
}

json LevelsJson(const std::vector<uint64_t>& seeds) { return json(seeds); }

// meta.json: who ran what, when, and how it ended.
class MetaFile {
 public:
  MetaFile(fs::path path, const Experiment& x, const TrainOptions& options, bool resuming)
      : path_(std::move(path)) {
    const std::string now = core::UtcTimestamp();
    if (resuming && fs::exists(path_)) {
      try {
        meta_ = json::parse(core::ReadFile(path_));
      } catch (const json::exception& e) {
        throw core::RuntimeError(path_.string() + ": not valid JSON (" + e.what() +
                                 "); use --overwrite to start the run again");
      }
      if (!meta_.is_object()) throw core::RuntimeError(path_.string() + ": expected a JSON object");
      meta_["resumed_at"].push_back(now);
    } else {
      meta_ = json::object();
      meta_["format"] = "mira-meta-v1";
      meta_["started_at"] = now;
      meta_["resumed_at"] = json::array();
    }
    meta_["version"] = core::Version();
    meta_["git_sha"] = core::GitSha();
    meta_["git_dirty"] = core::GitDirty();
    meta_["argv"] = options.argv;
    meta_["host"] = core::HostName();
    meta_["pid"] = static_cast<int64_t>(getpid());
    meta_["experiment"] = x.name;
    meta_["variant"] = x.variant;
    meta_["method"] = x.method;
    meta_["env"] = x.env.name;
    meta_["config_hash"] = x.config.Hash();
    meta_["seeds"] = {{"run", x.seed},
                      {"train_levels", LevelsJson(x.train_levels)},
                      {"unseen_levels", LevelsJson(x.unseen_levels)}};
    meta_["ended_at"] = nullptr;
    meta_.erase("error");
  }

  void SetStatus(const std::string& status, const std::string& error = "") {
    meta_["status"] = status;
    if (status != "running") meta_["ended_at"] = core::UtcTimestamp();
    if (!error.empty()) meta_["error"] = error;
    core::WriteFileAtomic(path_, meta_.dump(2) + "\n");
  }

 private:
  fs::path path_;
  json meta_;
};

// The first line where two texts differ, for a readable "config changed" error.
std::string FirstDifference(const std::string& a, const std::string& b) {
  std::istringstream sa(a), sb(b);
  std::string la, lb;
  int line = 0;
  while (true) {
    ++line;
    const bool ga = static_cast<bool>(std::getline(sa, la));
    const bool gb = static_cast<bool>(std::getline(sb, lb));
    if (!ga && !gb) return "";
    if (!ga) la = "(end of file)";
    if (!gb) lb = "(end of file)";
    if (la != lb)
      return "line " + std::to_string(line) + ": run has '" + la + "', now '" + lb + "'";
  }
}

}  // namespace

TrainOutcome Train(const Experiment& x, core::RunDir& dir, const TrainOptions& options) {
  TrainOutcome outcome;
  const std::string config_yaml = x.config.ToYaml();
  if (dir.Finished()) {
    outcome.status = TrainOutcome::Status::kAlreadyDone;
    return outcome;
  }
  if (dir.Resuming()) {
    const fs::path old_config = dir.File("config.yaml");
    if (fs::exists(old_config)) {
      const std::string old_yaml = core::ReadFile(old_config);
      if (old_yaml != config_yaml) {
        throw core::ConfigError(old_config.string() +
                                ": the run was started with a different config (" +
                                FirstDifference(old_yaml, config_yaml) +
                                "); use --overwrite to start it again with this one");
      }
    }
  }
  for (const char* sub : {"eval", "memory", "llm", "checkpoints"}) {
    core::CreateDirectories(dir.File(sub));
  }
  core::WriteFileAtomic(dir.File("config.yaml"), config_yaml);
  MetaFile meta(dir.File("meta.json"), x, options, dir.Resuming());
  meta.SetStatus("running");

  try {
    // No checkpoint can be restored yet (the random method has no state worth keeping), so a
    // resumed run starts its logs again: same seed, same rows.
    auto progress = core::CsvWriter::Create(dir.File("progress.csv"), ProgressColumns());
    auto episodes = core::CsvWriter::Create(dir.File("episodes.csv"), EpisodeColumns());
    auto method = MakeMethod(x);

    const int64_t total_frames = x.config.Int("train.total_frames");
    const int64_t batch = x.config.Int("train.batch_size");
    EpisodeWindow window(static_cast<size_t>(x.config.Int("train.stats_window")));
    IterationStats stats;
    std::vector<EpisodeRecord> finished;
    const double start = core::MonotonicSeconds();
    while (stats.total_timesteps < total_frames) {
      if (options.stop && options.stop->load()) {
        meta.SetStatus("interrupted");
        outcome.status = TrainOutcome::Status::kInterrupted;
        outcome.last = stats;
        return outcome;
      }
      IterationStats next;
      finished.clear();
      const double t0 = core::MonotonicSeconds();
      const int64_t steps =
          method->Iterate(std::min(batch, total_frames - stats.total_timesteps), finished, next);
      const double t1 = core::MonotonicSeconds();
      next.total_timesteps = stats.total_timesteps + steps;
      next.iterations = stats.iterations + 1;
      next.episodes = stats.episodes;
      for (const auto& e : finished) {
        window.Add(e);
        ++next.episodes;
        episodes.WriteRow(std::vector<std::string>{
            core::CsvCell(next.episodes), core::CsvCell(next.total_timesteps),
            core::CsvCell(next.iterations), core::CsvCell(int64_t{e.env_index}),
            core::CsvCell(static_cast<int64_t>(e.level)), core::CsvCell(e.episode_return),
            core::CsvCell(int64_t{e.length}), e.success ? "1" : "0", e.terminated ? "1" : "0",
            e.truncated ? "1" : "0"});
      }
      window.Fill(next);
      next.time_elapsed = t1 - start;
      next.fps = t1 > t0 ? static_cast<double>(steps) / (t1 - t0) : 0.0;
      progress.WriteRow(ProgressRow(next));
      stats = next;
      if (options.progress) options.progress->OnIteration(stats, total_frames);
    }

    json summary = {{"format", "mira-summary-v1"},
                    {"status", "done"},
                    {"experiment", x.name},
                    {"variant", x.variant},
                    {"method", x.method},
                    {"env", x.env.name},
                    {"seed", x.seed},
                    {"config_hash", x.config.Hash()},
                    {"total_timesteps", stats.total_timesteps},
                    {"iterations", stats.iterations},
                    {"episodes", stats.episodes},
                    {"time_elapsed", stats.time_elapsed}};
    const auto number_or_null = [](double v) { return std::isnan(v) ? json(nullptr) : json(v); };
    summary["final"] = {{"rollout/ep_rew_mean", number_or_null(stats.ep_rew_mean)},
                        {"rollout/ep_len_mean", number_or_null(stats.ep_len_mean)},
                        {"rollout/success_rate", number_or_null(stats.success_rate)}};
    meta.SetStatus("done");
    // Written last: its presence marks the run as finished.
    core::WriteFileAtomic(dir.File("summary.json"), summary.dump(2) + "\n");
    outcome.last = stats;
    return outcome;
  } catch (const std::exception& e) {
    try {
      meta.SetStatus("failed", e.what());
    } catch (...) {
      // The original error matters more than a failure to record it.
    }
    throw;
  }
}

}  // namespace mira::methods
