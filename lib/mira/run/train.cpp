#include "mira/run/train.h"

#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <deque>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "mira/core/blob.h"
#include "mira/core/check.h"
#include "mira/core/csv.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/rng.h"
#include "mira/core/run_files.h"
#include "mira/core/sys.h"
#include "mira/core/tensorboard.h"
#include "mira/core/version.h"
#include "mira/methods/method.h"

namespace mira::run {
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

// A progress row as TensorBoard scalars (empty cells, NaN, are left out by the writer).
std::vector<std::pair<std::string, double>> Scalars(const std::vector<std::string>& columns,
                                                    const std::vector<std::string>& row) {
  std::vector<std::pair<std::string, double>> out;
  for (size_t i = 0; i < columns.size() && i < row.size(); ++i) {
    double v = std::nan("");
    if (!row[i].empty()) {
      try {
        v = std::stod(row[i]);
      } catch (const std::exception&) {
      }
    }
    out.emplace_back(columns[i], v);
  }
  return out;
}

// tb/ holds one event file that mirrors progress.csv: made afresh at every (re)start from the
// rows progress.csv keeps, so a resumed run's file has no steps the resume cut back, then
// appended with every row. The files of earlier sessions go once the new one holds their rows.
std::optional<core::EventFileWriter> StartEvents(const fs::path& run_dir,
                                                 const std::vector<std::string>& columns) {
  const fs::path tb = core::RunFolder(run_dir).TensorboardDir();
  std::vector<fs::path> old;
  if (fs::is_directory(tb)) {
    for (const auto& e : fs::directory_iterator(tb)) {
      if (e.path().filename().string().rfind("events.out.tfevents.", 0) == 0)
        old.push_back(e.path());
    }
  }
  core::EventFileWriter w(tb);
  const fs::path progress = core::RunFolder(run_dir).Progress();
  if (fs::exists(progress)) {
    std::istringstream in(core::ReadFile(progress));
    std::string line;
    std::getline(in, line);  // the header
    const double now = static_cast<double>(std::time(nullptr));
    std::vector<std::vector<std::string>> rows;
    while (std::getline(in, line)) rows.push_back(core::ParseCsvLine(line));
    // Wall times: the rows' elapsed seconds, ending now.
    const double last_elapsed = rows.empty() || rows.back().size() < 4 || rows.back()[3].empty()
                                    ? 0.0
                                    : std::stod(rows.back()[3]);
    for (const auto& row : rows) {
      if (row.size() != columns.size() || row[0].empty()) continue;
      const double elapsed = row[3].empty() ? last_elapsed : std::stod(row[3]);
      w.Write(now - (last_elapsed - elapsed), std::stoll(row[0]), Scalars(columns, row));
    }
  }
  std::error_code ec;
  for (const fs::path& p : old) fs::remove(p, ec);
  return w;
}

std::vector<std::string> ProgressRow(const methods::IterationStats& s, size_t extra_columns) {
  using core::CsvCell;
  MIRA_CHECK(s.extra.size() == extra_columns, "a method filled the wrong number of columns");
  std::vector<std::string> row = {
      CsvCell(s.total_timesteps),      CsvCell(s.iterations),   CsvCell(s.episodes),
      CsvCell(s.time_elapsed),         CsvCell(s.fps),          CsvCell(s.ep_rew_mean),
      CsvCell(s.ep_len_mean),          CsvCell(s.success_rate), CsvCell(s.approx_kl),
      CsvCell(s.clip_fraction),        CsvCell(s.entropy_loss), CsvCell(s.explained_variance),
      CsvCell(s.policy_gradient_loss), CsvCell(s.value_loss),   CsvCell(s.loss),
      CsvCell(s.learning_rate),        CsvCell(s.grad_norm)};
  for (double v : s.extra) row.push_back(CsvCell(v));
  return row;
}

// Rolling means over the last `window` finished episodes (Stable-Baselines3's ep_info_buffer).
class EpisodeWindow {
 public:
  explicit EpisodeWindow(size_t window) : window_(window) {}
  void Add(const env::Episode& e) {
    records_.push_back(e);
    if (records_.size() > window_) records_.pop_front();
  }
  const std::deque<env::Episode>& Records() const { return records_; }
  void Fill(methods::IterationStats& s) const {
    if (records_.empty()) return;
    double r = 0, l = 0, w = 0;
    for (const auto& e : records_) {
      r += e.episode_return;
      l += e.length;
      w += e.Success() ? 1.0 : 0.0;
    }
    const double n = static_cast<double>(records_.size());
    s.ep_rew_mean = r / n;
    s.ep_len_mean = l / n;
    s.success_rate = w / n;
  }

 private:
  size_t window_;
  std::deque<env::Episode> records_;
};

// meta.json: who ran what, when, and how it ended.
class MetaFile {
 public:
  MetaFile(fs::path path, const experiment::Experiment& x, const TrainOptions& options,
           bool resuming)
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
                      {"train_levels", LevelSetJson(x.config.Levels("env.train_levels"))},
                      {"unseen_levels", LevelSetJson(x.config.Levels("eval.unseen_levels"))}};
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

// Every key of a resolved config (YAML nested by section) with its value as flow YAML.
void FlattenYaml(const YAML::Node& node, const std::string& prefix,
                 std::map<std::string, std::string>& out) {
  if (node.IsMap()) {
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      FlattenYaml(kv.second, prefix.empty() ? key : prefix + "." + key, out);
    }
    return;
  }
  YAML::Emitter e;
  e << YAML::Flow << node;
  out[prefix] = e.c_str();
}

// "train.batch_size (run: 1000, now: 500), seed (run: 3, now: 4)": the keys whose values differ
// between two resolved configs; "" when both read alike (or either does not parse).
std::string DifferingKeys(const std::string& old_yaml, const std::string& new_yaml) {
  std::map<std::string, std::string> a, b;
  try {
    FlattenYaml(YAML::Load(old_yaml), "", a);
    FlattenYaml(YAML::Load(new_yaml), "", b);
  } catch (const YAML::Exception&) {
    return "";
  }
  std::vector<std::string> diffs;
  const auto value = [](const std::map<std::string, std::string>& m, const std::string& k) {
    const auto it = m.find(k);
    return it == m.end() ? std::string("(not set)") : it->second;
  };
  std::set<std::string> keys;
  for (const auto& [k, v] : a) keys.insert(k);
  for (const auto& [k, v] : b) keys.insert(k);
  for (const std::string& k : keys) {
    const std::string va = value(a, k), vb = value(b, k);
    if (va != vb) diffs.push_back(k + " (run: " + va + ", now: " + vb + ")");
  }
  std::string out;
  for (size_t i = 0; i < diffs.size() && i < 10; ++i) out += (i ? ", " : "") + diffs[i];
  if (diffs.size() > 10) out += fmt::format(" and {} more", diffs.size() - 10);
  return out;
}

constexpr std::string_view kCheckpointMagic = "miraCKP1";
constexpr uint32_t kCheckpointVersion = 1;

// What a checkpoint holds besides the method's own state.
struct Checkpoint {
  std::string config_hash;
  methods::IterationStats stats;  // the counters (time/*) of the last iteration written
  double best_return = -1e300;
  std::vector<env::Episode> window;
  std::string policy;  // the policy network's blob ("" when the method has none)
  std::string method_state;
};

std::string SerializeCheckpoint(const Checkpoint& c) {
  core::BlobWriter w(kCheckpointMagic, kCheckpointVersion);
  w.String(c.config_hash);
  w.U64(static_cast<uint64_t>(c.stats.total_timesteps));
  w.U64(static_cast<uint64_t>(c.stats.iterations));
  w.U64(static_cast<uint64_t>(c.stats.episodes));
  w.F64(c.stats.time_elapsed);
  w.F64(c.best_return);
  w.U32(static_cast<uint32_t>(c.window.size()));
  for (const auto& e : c.window) {
    w.I32(e.env_index);
    w.U64(e.level);
    w.F64(e.episode_return);
    w.I32(e.length);
    w.U8(static_cast<uint8_t>((e.Success() ? 1 : 0) | (e.terminated ? 2 : 0) |
                              (e.truncated ? 4 : 0)));
  }
  w.String(c.policy);
  w.String(c.method_state);
  return w.Finish();
}

Checkpoint ParseCheckpoint(const fs::path& path) {
  const std::string blob = core::ReadFile(path);
  core::BlobReader in(blob, kCheckpointMagic, kCheckpointVersion, "checkpoint " + path.string());
  Checkpoint c;
  c.config_hash = in.String();
  c.stats.total_timesteps = static_cast<int64_t>(in.U64());
  c.stats.iterations = static_cast<int64_t>(in.U64());
  c.stats.episodes = static_cast<int64_t>(in.U64());
  c.stats.time_elapsed = in.F64();
  c.best_return = in.F64();
  const uint32_t count = in.U32();
  if (count > 10'000'000) in.Fail("implausible episode window");
  c.window.resize(count);
  for (auto& e : c.window) {
    e.env_index = in.I32();
    e.level = in.U64();
    e.episode_return = in.F64();
    e.length = in.I32();
    const uint8_t flags = in.U8();
    e.terminated = flags & 2, e.truncated = flags & 4;  // bit 1, success, follows from them
  }
  c.policy = in.String();
  c.method_state = in.String();
  in.ExpectEnd();
  return c;
}

}  // namespace

json LevelSetJson(const core::LevelSet& levels) {
  if (levels.as_range && !levels.seeds.empty()) {
    return {{"count", levels.seeds.size()}, {"start", levels.seeds.front()}};
  }
  return json(levels.seeds);
}

std::vector<uint64_t> LevelSeedsFromJson(const json& levels) {
  const auto seed = [](const json& v) { return v.is_number_unsigned(); };
  if (levels.is_object() && levels.size() == 2 && levels.contains("count") &&
      levels.contains("start") && seed(levels["count"]) && seed(levels["start"])) {
    const uint64_t count = levels["count"], start = levels["start"];
    // Configs allow a million seeds; a count far above that is a damaged file, not a run's.
    const bool beyond = count > 0 && start > std::numeric_limits<uint64_t>::max() - (count - 1);
    if (beyond || count > 100'000'000) {
      throw core::RuntimeError("level set {count: " + std::to_string(count) +
                               ", start: " + std::to_string(start) + "} is out of range");
    }
    std::vector<uint64_t> out(count);
    for (uint64_t i = 0; i < count; ++i) out[i] = start + i;
    return out;
  }
  if (levels.is_array() && std::all_of(levels.begin(), levels.end(), seed)) {
    return levels.get<std::vector<uint64_t>>();
  }
  throw core::RuntimeError(
      "expected a level set as {\"count\": N, \"start\": S} or a list of seeds, got " +
      levels.dump().substr(0, 80));
}

std::string LoadPolicyBlob(const fs::path& checkpoint, const std::string& config_hash) {
  const Checkpoint c = ParseCheckpoint(checkpoint);
  if (!config_hash.empty() && c.config_hash != config_hash) {
    throw core::RuntimeError(checkpoint.string() +
                             ": written by a run with another config (config hash differs)");
  }
  if (c.policy.empty()) {
    throw core::RuntimeError(checkpoint.string() + ": this method has no policy network");
  }
  return c.policy;
}

CheckpointInfo ReadCheckpointInfo(const fs::path& checkpoint) {
  const Checkpoint c = ParseCheckpoint(checkpoint);
  return {c.stats.iterations, c.stats.total_timesteps};
}

std::optional<IntactCheckpoint> OtherIntactCheckpoint(const fs::path& run_dir,
                                                      const fs::path& damaged,
                                                      const std::string& config_hash) {
  for (const char* name : {"best", "last"}) {
    const fs::path path = core::RunFolder(run_dir).Checkpoint(name);
    std::error_code ec;
    if (!fs::is_regular_file(path, ec) || fs::equivalent(path, damaged, ec)) continue;
    try {
      const Checkpoint c = ParseCheckpoint(path);
      if (c.config_hash != config_hash) continue;
      return IntactCheckpoint{name, path, {c.stats.iterations, c.stats.total_timesteps}};
    } catch (const core::RuntimeError&) {
      // Damaged too: nothing to suggest.
    }
  }
  return std::nullopt;
}

void CheckSameConfig(const experiment::Experiment& x, const core::RunDir& dir) {
  if (!dir.Resuming() && !dir.Finished()) return;
  const fs::path old_config = dir.Folder().Config();
  if (!fs::exists(old_config)) return;  // killed before it was written
  const std::string old_yaml = core::ReadFile(old_config);
  const std::string config_yaml = x.config.ToYaml();
  if (old_yaml == config_yaml) return;
  // Written before a key was renamed (env.num_dists), the run's config reads back, resolved by
  // this build, as the config it was: the same run.
  try {
    if (experiment::LoadExperiment(old_config, {}).config.ToYaml() == config_yaml) return;
  } catch (const std::runtime_error&) {
    // It no longer resolves: the differences below say why the configs differ.
  }
  std::string keys = DifferingKeys(old_yaml, config_yaml);
  keys = keys.empty() ? FirstDifference(old_yaml, config_yaml) : "keys that differ: " + keys;
  if (dir.Finished()) {
    throw core::ConfigError(old_config.string() +
                            ": the finished run was made with a different config (" + keys +
                            "); --resume leaves a finished run as it is: use --overwrite to run "
                            "it again with this config, or another run folder");
  }
  throw core::ConfigError(old_config.string() + ": the run was started with a different config (" +
                          keys + "); use --overwrite to start it again with this one");
}

namespace {

// Where a run stands between iterations: its counters, the episode window, the best mean return
// checkpointed so far, and its two logs open for appending.
struct RunState {
  explicit RunState(size_t window_size) : window(window_size) {}
  methods::IterationStats stats;
  EpisodeWindow window;
  double best_return = -1e300;
  std::optional<core::CsvWriter> progress, episodes;
};

// A new run (or one killed before its first checkpoint) starts from the beginning; a resumed one
// continues from last.ckpt, with its logs cut back to what that checkpoint had written.
RunState StartOrResume(const experiment::Experiment& x, const core::RunDir& dir,
                       methods::Method& method, const std::vector<std::string>& columns) {
  RunState st(static_cast<size_t>(x.train.stats_window));
  const std::string config_hash = x.config.Hash();
  const fs::path last_path = dir.Folder().Checkpoint("last");
  if (!dir.Resuming() || !fs::exists(last_path)) {
    st.progress.emplace(core::CsvWriter::Create(dir.Folder().Progress(), columns));
    st.episodes.emplace(core::CsvWriter::Create(dir.Folder().Episodes(), EpisodeColumns()));
    return st;
  }
  Checkpoint c;
  try {
    c = ParseCheckpoint(last_path);
  } catch (const core::RuntimeError& e) {
    const auto best = OtherIntactCheckpoint(dir.Path(), last_path, config_hash);
    if (!best) throw;
    // Resuming from it is resuming from an earlier iteration: the same cut-back logs.
    throw core::RuntimeError(fmt::format(
        "{}; {} is intact (iteration {}, {} frames): copy it over {} and run --resume again "
        "to continue from there (the logs are cut back to that iteration), or start again "
        "with --overwrite",
        e.what(), best->path.string(), best->info.iterations, best->info.total_timesteps,
        last_path.string()));
  }
  if (c.config_hash != config_hash) {
    throw core::ConfigError(last_path.string() +
                            ": written with another config (its hash differs from "
                            "config.yaml's); use --overwrite to start again");
  }
  method.LoadState(c.method_state);
  st.stats.total_timesteps = c.stats.total_timesteps;
  st.stats.iterations = c.stats.iterations;
  st.stats.episodes = c.stats.episodes;
  st.stats.time_elapsed = c.stats.time_elapsed;
  st.best_return = c.best_return;
  for (const auto& e : c.window) st.window.Add(e);
  st.progress.emplace(core::CsvWriter::Resume(dir.Folder().Progress(), columns,
                                              static_cast<size_t>(c.stats.iterations)));
  st.episodes.emplace(core::CsvWriter::Resume(dir.Folder().Episodes(), EpisodeColumns(),
                                              static_cast<size_t>(c.stats.episodes)));
  spdlog::info("resumed from {} at iteration {} ({} frames)", last_path.string(),
               st.stats.iterations, st.stats.total_timesteps);
  return st;
}

// Writes last.ckpt (and best.ckpt when the mean return is the best so far), atomically.
class CheckpointWriter {
 public:
  CheckpointWriter(const core::RunDir& dir, std::string config_hash, int64_t iteration)
      : last_(dir.Folder().Checkpoint("last")),
        best_(dir.Folder().Checkpoint("best")),
        config_hash_(std::move(config_hash)),
        checkpointed_at_(iteration) {}

  void Write(RunState& st, const methods::Method& method) {
    Checkpoint c;
    c.config_hash = config_hash_;
    c.stats = st.stats;
    c.window.assign(st.window.Records().begin(), st.window.Records().end());
    if (const nn::ActorCritic* policy = method.Policy()) c.policy = policy->Save();
    c.method_state = method.SaveState();
    const bool best = !std::isnan(st.stats.ep_rew_mean) && st.stats.ep_rew_mean > st.best_return;
    if (best) st.best_return = st.stats.ep_rew_mean;
    c.best_return = st.best_return;
    const std::string blob = SerializeCheckpoint(c);
    try {
      core::WriteFileAtomic(last_, blob);
      if (best) core::WriteFileAtomic(best_, blob);
    } catch (const core::RuntimeError& e) {
      // Atomic writes leave the previous checkpoint as it was: say so, and how to go on.
      throw core::RuntimeError(
          checkpointed_at_ > 0
              ? fmt::format("{} (iteration {}; the checkpoint of iteration {} is intact: make "
                            "room and run again with --resume)",
                            e.what(), st.stats.iterations, checkpointed_at_)
              : fmt::format("{} (iteration {}; no checkpoint was written yet)", e.what(),
                            st.stats.iterations));
    }
    checkpointed_at_ = st.stats.iterations;
  }

 private:
  fs::path last_, best_;
  std::string config_hash_;
  int64_t checkpointed_at_;  // the iteration last.ckpt holds
};

// One row of episodes.csv per finished episode of iteration `next`.
void WriteEpisodeRows(core::CsvWriter& episodes, EpisodeWindow& window,
                      const std::vector<env::Episode>& finished, methods::IterationStats& next) {
  for (const auto& e : finished) {
    window.Add(e);
    ++next.episodes;
    episodes.WriteRow(std::vector<std::string>{
        core::CsvCell(next.episodes), core::CsvCell(next.total_timesteps),
        core::CsvCell(next.iterations), core::CsvCell(int64_t{e.env_index}),
        core::CsvCell(static_cast<int64_t>(e.level)), core::CsvCell(e.episode_return),
        core::CsvCell(int64_t{e.length}), e.Success() ? "1" : "0", e.terminated ? "1" : "0",
        e.truncated ? "1" : "0"});
  }
}

// summary.json of a finished run.
json SummaryJson(const experiment::Experiment& x, const methods::IterationStats& stats) {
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
  return summary;
}

}  // namespace

TrainOutcome Train(const experiment::Experiment& x, core::RunDir& dir,
                   const TrainOptions& options) {
  TrainOutcome outcome;
  const std::string config_yaml = x.config.ToYaml();
  CheckSameConfig(x, dir);
  if (dir.Finished()) {
    outcome.status = TrainOutcome::Status::kAlreadyDone;
    return outcome;
  }
  if (dir.TemporariesRemoved() > 0) {
    spdlog::info("removed {} half-written temporary file(s) the killed run left in {}",
                 dir.TemporariesRemoved(), dir.Path().string());
  }
  // meta.json first: it is what marks the folder as a mira run (core/run_dir.h).
  MetaFile meta(dir.Folder().Meta(), x, options, dir.Resuming());
  meta.SetStatus("running");
  const core::RunFolder folder = dir.Folder();
  for (const fs::path& sub :
       {folder.EvalDir(), folder.MemoryDir(), folder.LlmDir(), folder.CheckpointsDir()}) {
    core::CreateDirectories(sub);
  }
  core::WriteFileAtomic(dir.Folder().Config(), config_yaml);

  try {
    auto method = methods::MakeMethod(x);
    std::vector<std::string> columns = ProgressColumns();
    const std::vector<std::string> extra_columns = method->ExtraColumns();
    columns.insert(columns.end(), extra_columns.begin(), extra_columns.end());
    RunState st = StartOrResume(x, dir, *method, columns);
    std::optional<core::EventFileWriter> events =
        x.train.tensorboard ? StartEvents(dir.Path(), columns) : std::nullopt;
    method->Begin(dir.Folder(), st.stats.iterations > 0);
    CheckpointWriter checkpoints(dir, x.config.Hash(), st.stats.iterations);

    const int64_t total_frames = x.train.total_frames;
    const int64_t checkpoint_every = x.train.checkpoint_every;
    std::vector<env::Episode> finished;
    const double start = core::MonotonicSeconds() - st.stats.time_elapsed;
    while (st.stats.total_timesteps < total_frames) {
      if (options.stop && options.stop->load()) {
        // Keep the work done so far: --resume continues from this iteration.
        if (st.stats.iterations > 0) checkpoints.Write(st, *method);
        meta.SetStatus("interrupted");
        outcome.status = TrainOutcome::Status::kInterrupted;
        outcome.last = st.stats;
        return outcome;
      }
      methods::IterationStats next;
      finished.clear();
      const double t0 = core::MonotonicSeconds();
      int64_t steps = 0;
      try {
        steps = method->Iterate(finished, next);
      } catch (const core::RuntimeError& e) {
        throw core::RuntimeError("iteration " + std::to_string(st.stats.iterations + 1) + ": " +
                                 e.what() + " (the last checkpoint is intact)");
      }
      const double t1 = core::MonotonicSeconds();
      next.total_timesteps = st.stats.total_timesteps + steps;
      next.iterations = st.stats.iterations + 1;
      next.episodes = st.stats.episodes;
      WriteEpisodeRows(*st.episodes, st.window, finished, next);
      st.window.Fill(next);
      next.time_elapsed = t1 - start;
      next.fps = t1 > t0 ? static_cast<double>(steps) / (t1 - t0) : 0.0;
      const std::vector<std::string> row = ProgressRow(next, extra_columns.size());
      st.progress->WriteRow(row);
      if (events) {
        events->Write(static_cast<double>(std::time(nullptr)), next.total_timesteps,
                      Scalars(columns, row));
      }
      st.stats = next;
      const bool last = st.stats.total_timesteps >= total_frames;
      method->AfterIteration(st.stats, dir.Folder(), last);
      if (last || (checkpoint_every > 0 && st.stats.iterations % checkpoint_every == 0)) {
        checkpoints.Write(st, *method);
      }
      if (options.progress) options.progress->OnIteration(st.stats, total_frames);
    }

    meta.SetStatus("done");
    // Written last: its presence marks the run as finished.
    core::WriteFileAtomic(dir.Folder().Summary(), SummaryJson(x, st.stats).dump(2) + "\n");
    outcome.last = st.stats;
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

}  // namespace mira::run
