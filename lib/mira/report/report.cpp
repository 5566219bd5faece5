#include "mira/report/report.h"

#include <fmt/format.h>
#include <glob.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <tuple>
#include <variant>

#include "mira/core/config.h"
#include "mira/core/csv.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/json_depth.h"
#include "mira/core/run_files.h"
#include "mira/experiment/experiment.h"
#include "mira/experiment/methods.h"

namespace mira::report {

namespace fs = std::filesystem;
using nlohmann::json;

std::string FormatFrames(double v) {
  if (std::isnan(v)) return "-";
  if (v < 0) return "-" + FormatFrames(-v);  // a difference of two frame counts
  if (v >= 1e6) return fmt::format("{:.2f}M", v / 1e6);
  if (v >= 1e3) return fmt::format("{:.0f}k", v / 1e3);
  return fmt::format("{:.0f}", v);
}

namespace {

core::RuntimeError FileError(const fs::path& file, const std::string& why) {
  return core::RuntimeError(file.string() + ": " + why);
}

double Cell(const std::string& text) {
  if (text.empty()) return kNan;
  try {
    size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size()) return v;
  } catch (const std::exception&) {
  }
  return kNan;
}

// The lines of a text file (a torn last line without its newline is dropped).
std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  size_t from = 0;
  while (from < text.size()) {
    const size_t nl = text.find('\n', from);
    if (nl == std::string::npos) break;
    out.push_back(text.substr(from, nl - from));
    from = nl + 1;
  }
  return out;
}

// An evaluation file's mean return and success; throws naming the file.
void ReadEvalFile(const fs::path& file, EvalResult& out) {
  const std::vector<std::string> lines = Lines(core::ReadFile(file));
  if (lines.empty()) throw FileError(file, "empty evaluation file");
  const std::vector<std::string> header = core::ParseCsvLine(lines[0]);
  const auto col = [&](const char* name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw FileError(file, std::string("no column '") + name + "'");
    return static_cast<size_t>(it - header.begin());
  };
  const size_t ret = col("return"), success = col("success");
  double sum = 0, wins = 0;
  int n = 0;
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::vector<std::string> cells = core::ParseCsvLine(lines[i]);
    if (cells.size() != header.size()) {
      throw FileError(file, fmt::format("line {}: {} cells, the header has {}", i + 1, cells.size(),
                                        header.size()));
    }
    sum += Cell(cells[ret]);
    wins += Cell(cells[success]);
    ++n;
  }
  out.episodes = n;
  out.mean_return = n > 0 ? sum / n : kNan;
  out.success = n > 0 ? wins / n : kNan;
}

// A YAML document flattened to dotted keys; sequences (and maps inside them) in flow style.
void Flatten(const YAML::Node& node, const std::string& prefix,
             std::map<std::string, std::string>& out) {
  if (node.IsMap()) {
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      Flatten(kv.second, prefix.empty() ? key : prefix + "." + key, out);
    }
  } else if (node.IsScalar()) {
    out[prefix] = node.Scalar();
  } else if (node.IsNull()) {
    out[prefix] = "null";
  } else {
    YAML::Emitter e;
    e << YAML::Flow << node;
    out[prefix] = e.c_str();
  }
}

// The run's config.yaml, flattened (nothing when it has none).
void ReadConfig(const fs::path& dir, RunData& run) {
  const fs::path config = core::RunFolder(dir).Config();
  if (!fs::exists(config)) return;
  try {
    const YAML::Node doc = YAML::Load(core::ReadFile(config));
    if (!doc.IsMap()) throw FileError(config, "not a config (expected a mapping of keys)");
    Flatten(doc, "", run.config);
  } catch (const YAML::Exception& e) {
    throw FileError(config, std::string("not a readable config (") + e.what() + ")");
  }
  // A key under its former name (a run recorded before the rename) is read as the key it
  // became, as `mira train` reads it, so that older and newer runs of one config group together.
  const core::Schema& schema = experiment::ExperimentSchema();
  for (auto it = run.config.begin(); it != run.config.end();) {
    const core::KeySpec* renamed = schema.FindAlias(it->first);
    if (renamed == nullptr) {
      ++it;
      continue;
    }
    run.config.emplace(renamed->key, it->second);
    it = run.config.erase(it);
  }
}

// Every evaluation file of a run (eval/<protocol>_<frames>.csv) and the protocol a plain
// `mira eval --seeds unseen` writes for it (from its config; the schema's defaults where it has
// none).
void ReadEvals(const fs::path& dir, RunData& run) {
  const core::Schema& schema = experiment::ExperimentSchema();
  int64_t episodes = std::get<int64_t>(*schema.Find("eval.episodes")->value);
  bool greedy = std::get<bool>(*schema.Find("eval.greedy")->value);
  const fs::path config = core::RunFolder(dir).Config();
  try {
    if (const auto it = run.config.find("eval.episodes"); it != run.config.end()) {
      episodes = YAML::Load(it->second).as<int64_t>();
    }
    if (const auto it = run.config.find("eval.greedy"); it != run.config.end()) {
      greedy = YAML::Load(it->second).as<bool>();
    }
  } catch (const YAML::Exception& e) {
    throw FileError(config,
                    std::string("eval.episodes or eval.greedy unreadable (") + e.what() + ")");
  }
  run.default_eval = DefaultEvalProtocol(run.keys.at("method"), episodes, greedy).Name();
  const fs::path eval = core::RunFolder(dir).EvalDir();
  if (!fs::is_directory(eval)) return;
  for (const auto& entry : fs::directory_iterator(eval)) {
    if (entry.path().extension() != ".csv") continue;
    const std::string stem = entry.path().stem().string();
    const size_t cut = stem.rfind('_');
    if (cut == std::string::npos) continue;
    int64_t frames = 0;
    try {
      size_t used = 0;
      frames = std::stoll(stem.substr(cut + 1), &used);
      if (used != stem.size() - cut - 1) continue;
    } catch (const std::exception&) {
      continue;
    }
    const std::optional<EvalProtocol> p = ParseEvalProtocol(stem.substr(0, cut));
    if (!p) {
      // eval/unseen_<frames>.csv: written before every protocol had its own file name.
      if (stem.find('_') == cut) ++run.legacy_evals;
      continue;
    }
    EvalResult r;
    r.protocol = p->Name();
    r.frames = frames;
    r.file = entry.path();
    ReadEvalFile(entry.path(), r);
    if (r.episodes > 0) run.evals.push_back(std::move(r));
  }
  std::sort(run.evals.begin(), run.evals.end(), [](const EvalResult& a, const EvalResult& b) {
    return std::tie(a.protocol, a.frames) < std::tie(b.protocol, b.frames);
  });
}

bool HasGlob(const std::string& s) { return s.find_first_of("*?[") != std::string::npos; }

std::string Number(double v, int digits = 3) {
  if (std::isnan(v)) return "-";
  if (std::fabs(v) >= 1e5) return fmt::format("{:.0f}", v);
  return fmt::format("{:.{}f}", v, digits);
}

// A p-value: three decimals, or two significant digits below 0.001 (0.000 would read as
// "impossible" and hide how small it is).
std::string PValue(double p) {
  if (std::isnan(p)) return "-";
  if (p < 0.001) return fmt::format("{:.1e}", p);
  return fmt::format("{:.3f}", p);
}

// Frames as 632k / 1.2M.
std::string Frames(double v) { return FormatFrames(v); }

bool IsFrames(const std::string& metric) { return metric == "frames_to_success"; }

std::string Shown(const std::string& metric, double v) {
  if (IsFrames(metric)) return Frames(v);
  if (metric == "queries") return std::isnan(v) ? "-" : fmt::format("{:.1f}", v);
  if (metric == "time_to_return") return std::isnan(v) ? "-" : fmt::format("{:.1f} s", v);
  if (metric == "iteration_time") return std::isnan(v) ? "-" : fmt::format("{:.3f} s", v);
  return Number(v, metric == "return_per_query" ? 4 : 3);
}

}  // namespace

std::string EvalProtocol::Name() const {
  return fmt::format("{}_{}ep_{}_{}", seeds, episodes, mode, checkpoint);
}

std::string EvalProtocol::Describe() const {
  const std::string levels = seeds == "unseen"  ? "unseen levels"
                             : seeds == "train" ? "training levels"
                                                : "levels " + seeds;
  const std::string actions = mode == "plans" ? "the LLM's plans" : mode + " actions";
  const std::string from = checkpoint == "last" || checkpoint == "best"
                               ? checkpoint + " checkpoint"
                               : "checkpoint " + checkpoint;
  return fmt::format("{}, {} episodes, {}, {}", levels, episodes, actions, from);
}

std::string EvalProtocol::FileName(int64_t frames) const {
  return fmt::format("{}_{}.csv", Name(), frames);
}

std::optional<EvalProtocol> ParseEvalProtocol(const std::string& name) {
  std::vector<std::string> parts;
  std::stringstream in(name);
  for (std::string part; std::getline(in, part, '_');) parts.push_back(part);
  if (parts.size() != 4 || name.empty() || name.back() == '_') return std::nullopt;
  EvalProtocol p;
  p.seeds = parts[0];
  const bool range = std::regex_match(p.seeds, std::regex("[0-9]+-[0-9]+"));
  if (p.seeds != "unseen" && p.seeds != "train" && !range) return std::nullopt;
  if (!std::regex_match(parts[1], std::regex("[1-9][0-9]{0,8}ep"))) return std::nullopt;
  p.episodes = std::stoll(parts[1]);
  p.mode = parts[2];
  if (p.mode != "sampled" && p.mode != "greedy" && p.mode != "plans") return std::nullopt;
  p.checkpoint = parts[3];
  if (p.checkpoint != "last" && p.checkpoint != "best" &&
      !std::regex_match(p.checkpoint, std::regex("file-[A-Za-z0-9.-]+"))) {
    return std::nullopt;
  }
  return p;
}

EvalProtocol DefaultEvalProtocol(const std::string& method, int64_t episodes, bool greedy) {
  EvalProtocol p;
  p.episodes = episodes;
  // A method this build does not know (a run folder from elsewhere) is read as a policy.
  const experiment::MethodInfo* info = experiment::FindMethod(method);
  const bool plans = info != nullptr && info->evaluation == experiment::Evaluation::kPlans;
  p.mode = plans ? "plans" : greedy ? "greedy" : "sampled";
  return p;
}

const EvalResult* RunData::Eval(const std::string& protocol) const {
  const EvalResult* best = nullptr;
  for (const EvalResult& e : evals) {
    if (e.protocol == protocol && (best == nullptr || e.frames > best->frames)) best = &e;
  }
  return best;
}

int RunData::Column(const std::string& name) const {
  const auto it = std::find(columns.begin(), columns.end(), name);
  return it == columns.end() ? -1 : static_cast<int>(it - columns.begin());
}

RunData LoadRun(const fs::path& dir) {
  RunData run;
  run.dir = dir;
  const fs::path meta_file = core::RunFolder(dir).Meta();
  if (!fs::exists(meta_file)) throw FileError(dir, "not a run folder (no meta.json)");
  const std::string meta_text = core::ReadFile(meta_file);
  if (core::JsonNestingDepth(meta_text) > core::kMaxJsonDepth) {
    throw FileError(meta_file, "nested too deeply");
  }
  json meta;
  try {
    meta = json::parse(meta_text);
  } catch (const std::exception& e) {
    throw FileError(meta_file, std::string("not JSON: ") + e.what());
  }
  for (const char* key : {"experiment", "variant", "method", "env", "status"}) {
    const auto it = meta.find(key);
    if (it == meta.end() || !it->is_string()) {
      throw FileError(meta_file, std::string("no string \"") + key + "\"");
    }
    run.keys[key] = it->get<std::string>();
  }
  const auto seeds = meta.find("seeds");
  if (seeds == meta.end() || !seeds->is_object() || !seeds->contains("run") ||
      !(*seeds)["run"].is_number_unsigned()) {
    throw FileError(meta_file, "no \"seeds\": {\"run\": <seed>}");
  }
  run.keys["seed"] = std::to_string((*seeds)["run"].get<uint64_t>());

  const fs::path progress = core::RunFolder(dir).Progress();
  if (!fs::exists(progress)) throw FileError(dir, "no progress.csv");
  const std::vector<std::string> lines = Lines(core::ReadFile(progress));
  if (lines.empty()) throw FileError(progress, "empty (no header)");
  run.columns = core::ParseCsvLine(lines[0]);
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::vector<std::string> cells = core::ParseCsvLine(lines[i]);
    if (cells.size() != run.columns.size()) {
      throw FileError(progress, fmt::format("line {}: {} cells, the header has {}", i + 1,
                                            cells.size(), run.columns.size()));
    }
    std::vector<double> row(cells.size());
    for (size_t k = 0; k < cells.size(); ++k) row[k] = Cell(cells[k]);
    run.rows.push_back(std::move(row));
  }
  for (const char* c : {"time/total_timesteps", "rollout/ep_rew_mean", "rollout/success_rate"}) {
    if (run.Column(c) < 0) throw FileError(progress, std::string("no column '") + c + "'");
  }
  ReadConfig(dir, run);
  ReadEvals(dir, run);
  return run;
}

std::vector<fs::path> FindRuns(const std::vector<std::string>& patterns) {
  std::set<fs::path> seen;
  std::vector<fs::path> out;
  const auto add = [&](const fs::path& p) {
    const fs::path key = fs::weakly_canonical(p);
    if (seen.insert(key).second) out.push_back(p);
  };
  const auto visit = [&](const fs::path& p) {
    if (fs::exists(core::RunFolder(p).Meta())) {
      add(p);
      return true;
    }
    if (!fs::is_directory(p)) return false;
    bool any = false;
    for (auto it = fs::recursive_directory_iterator(p); it != fs::recursive_directory_iterator();
         ++it) {
      if (it->is_directory() && !it->is_symlink() &&
          fs::exists(core::RunFolder(it->path()).Meta())) {
        add(it->path());
        it.disable_recursion_pending();  // a run folder holds no runs
        any = true;
      }
    }
    return any;
  };
  for (const std::string& pattern : patterns) {
    bool found = false;
    if (HasGlob(pattern)) {
      glob_t g{};
      if (::glob(pattern.c_str(), 0, nullptr, &g) == 0) {
        for (size_t i = 0; i < g.gl_pathc; ++i) found = visit(g.gl_pathv[i]) || found;
      }
      ::globfree(&g);
    } else {
      found = visit(pattern);
    }
    if (!found) throw core::UsageError("'" + pattern + "' names no run folder (no meta.json)");
  }
  std::sort(out.begin(), out.end());
  return out;
}

const std::vector<std::string>& MetricNames() {
  static const std::vector<std::string> names = {
      "final_return",   "final_success", "frames_to_success", "sr90_return", "time_to_return",
      "iteration_time", "queries",       "return_per_query",  "eval_return", "eval_success"};
  return names;
}

std::string MetricTitle(const std::string& m, double threshold) {
  const int pct = static_cast<int>(std::lround(threshold * 100));
  if (m == "final_return") return "final return";
  if (m == "final_success") return "final success";
  if (m == "frames_to_success") return fmt::format("frames to {}% success", pct);
  if (m == "sr90_return") return fmt::format("SR{}Return", pct);
  if (m == "time_to_return") return "wall time to return";
  if (m == "iteration_time") return "wall time per iteration";
  if (m == "queries") return "LLM queries";
  if (m == "return_per_query") return "return per query";
  if (m == "eval_return") return "unseen return";
  if (m == "eval_success") return "unseen success";
  return m;
}

double RunMetric(const RunData& run, const std::string& m, const ReportOptions& o) {
  if (run.rows.empty()) return kNan;
  const auto& last = run.rows.back();
  const int frames = run.Column("time/total_timesteps");
  const int ret = run.Column("rollout/ep_rew_mean");
  const int success = run.Column("rollout/success_rate");
  const auto queries = [&]() {
    double q = 0;
    for (const char* c : {"llm/queries_offline", "llm/queries_online"}) {
      const int k = run.Column(c);
      if (k >= 0 && !std::isnan(last[static_cast<size_t>(k)])) q += last[static_cast<size_t>(k)];
    }
    return q;
  };
  if (m == "final_return") return last[static_cast<size_t>(ret)];
  if (m == "final_success") return last[static_cast<size_t>(success)];
  if (m == "frames_to_success" || m == "sr90_return") {
    for (const auto& row : run.rows) {
      if (row[static_cast<size_t>(success)] >= o.threshold) {
        return m == "frames_to_success" ? row[static_cast<size_t>(frames)]
                                        : row[static_cast<size_t>(ret)];
      }
    }
    return kNan;
  }
  if (m == "time_to_return") {
    const int t = run.Column("time/time_elapsed");
    if (t < 0) return kNan;
    for (const auto& row : run.rows) {
      if (row[static_cast<size_t>(ret)] >= o.return_threshold) return row[static_cast<size_t>(t)];
    }
    return kNan;
  }
  if (m == "iteration_time") {
    // Everything the run spent, LLM questions included, over the iterations it ran.
    const int t = run.Column("time/time_elapsed");
    if (t < 0) return kNan;
    return last[static_cast<size_t>(t)] / static_cast<double>(run.rows.size());
  }
  if (m == "queries") return queries();
  if (m == "return_per_query") {
    const double q = queries();
    return q > 0 ? last[static_cast<size_t>(ret)] / q : kNan;
  }
  if (m == "eval_return" || m == "eval_success") {
    const EvalResult* e = run.Eval(o.eval_protocol.empty() ? run.default_eval : o.eval_protocol);
    if (e == nullptr) return kNan;
    return m == "eval_return" ? e->mean_return : e->success;
  }
  throw core::UsageError("unknown metric '" + m + "'");
}

const std::vector<std::string>& RunOnlyConfigKeys() {
  static const std::vector<std::string> keys = {"seed", "threads", "train.checkpoint_every",
                                                "memory.snapshot_every"};
  return keys;
}

namespace {

const std::vector<std::string>& RunKeys() {
  static const std::vector<std::string> keys = {"experiment", "variant", "method",
                                                "env",        "seed",    "status"};
  return keys;
}

bool IsRunKey(const std::string& k) {
  return std::find(RunKeys().begin(), RunKeys().end(), k) != RunKeys().end();
}

bool IsRunOnly(const std::string& k) {
  return std::find(RunOnlyConfigKeys().begin(), RunOnlyConfigKeys().end(), k) !=
         RunOnlyConfigKeys().end();
}

const std::string kUnset = "(unset)";

// The schema's default of a config key as config.yaml would hold it ("(unset)" for a key the
// schema does not have or that has no default).
const std::string& SchemaDefault(const std::string& k) {
  static std::map<std::string, std::string> cache;
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  if (const auto it = cache.find(k); it != cache.end()) return it->second;
  std::string text = kUnset;
  if (const core::KeySpec* spec = experiment::ExperimentSchema().Find(k); spec && spec->value) {
    std::map<std::string, std::string> flat;
    Flatten(YAML::Load("v: " + core::ConfigValueText(*spec->value)), "", flat);
    if (const auto it = flat.find("v"); it != flat.end()) text = it->second;
  }
  return cache.emplace(k, text).first->second;
}

// A grouping key's value for a run: a run key, else a config key. A key the run's config.yaml
// does not hold has the schema's default when it has one (a key added to mira after the run was
// made holds the behaviour the run had), else "(unset)": for a key the schema does not have,
// and for a section the run's config leaves out (memory.* for PPO, which does not use it).
std::string KeyValue(const RunData& run, const std::string& k) {
  if (const auto it = run.keys.find(k); it != run.keys.end()) return it->second;
  if (const auto it = run.config.find(k); it != run.config.end()) return it->second;
  // A section the run's config leaves out entirely is one its method does not use.
  const size_t dot = k.find('.');
  const std::string section = k.substr(0, dot == std::string::npos ? k.size() : dot + 1);
  const auto in_section = run.config.lower_bound(section);
  const bool has_section = dot == std::string::npos || (in_section != run.config.end() &&
                                                        in_section->first.rfind(section, 0) == 0);
  // Which keys a section with a kind holds depends on the kind (a step schedule has no start).
  const size_t last_dot = k.rfind('.');
  const bool kind_dependent =
      last_dot != std::string::npos && run.config.count(k.substr(0, last_dot) + ".kind") > 0;
  return has_section && !kind_dependent ? SchemaDefault(k) : kUnset;
}

// The config keys (run-only keys aside) in which `runs` do not all agree, with their values.
std::map<std::string, std::set<std::string>> ConfigDifferences(
    const std::vector<const RunData*>& runs) {
  std::set<std::string> keys;
  for (const RunData* r : runs) {
    for (const auto& [k, v] : r->config) {
      if (!IsRunOnly(k)) keys.insert(k);
    }
  }
  std::map<std::string, std::set<std::string>> out;
  for (const std::string& k : keys) {
    std::set<std::string> values;
    for (const RunData* r : runs) values.insert(KeyValue(*r, k));
    if (values.size() > 1) out[k] = std::move(values);
  }
  return out;
}

// "llm.online_budget (0, 10, 20), env.size (5, 8)", at most `max_keys` keys.
std::string DescribeDifferences(const std::map<std::string, std::set<std::string>>& diff,
                                size_t max_keys) {
  std::string out;
  size_t shown = 0;
  for (const auto& [k, values] : diff) {
    if (shown == max_keys) {
      out += fmt::format(" and {} more", diff.size() - shown);
      break;
    }
    std::string vs;
    for (const std::string& v : values) vs += (vs.empty() ? "" : ", ") + v;
    out += fmt::format("{}{} ({})", shown == 0 ? "" : ", ", k, vs);
    ++shown;
  }
  return out;
}

// Checks a --by key: a run key or a key of some run's config; a near miss is suggested.
void CheckGroupingKey(const std::string& k, const std::vector<RunData>& runs) {
  if (IsRunKey(k)) return;
  std::set<std::string> config_keys;
  for (const RunData& r : runs) {
    for (const auto& [key, v] : r.config) config_keys.insert(key);
  }
  if (config_keys.count(k) > 0) return;
  std::vector<std::string> candidates(config_keys.begin(), config_keys.end());
  candidates.insert(candidates.end(), RunKeys().begin(), RunKeys().end());
  const std::string best = core::ClosestMatch(k, candidates, 3);
  throw core::UsageError("--by " + k +
                         ": not a run key (experiment, variant, method, env, seed, status) nor "
                         "a key of the runs' config.yaml (such as llm.online_budget)" +
                         (best.empty() ? "" : "; did you mean " + best + "?"));
}

}  // namespace

std::vector<std::string> KeyColumns(const Report& r) {
  if (r.options.by.empty()) return {"group", "method", "env"};
  return r.options.by;
}

Report BuildReport(const std::vector<RunData>& all_runs, const ReportOptions& options) {
  for (const std::string& k : options.by) CheckGroupingKey(k, all_runs);
  Report report;
  report.options = options;
  report.metrics = options.metrics.empty() ? MetricNames() : options.metrics;
  for (const std::string& m : report.metrics) {
    if (std::find(MetricNames().begin(), MetricNames().end(), m) == MetricNames().end()) {
      std::string all;
      for (const auto& n : MetricNames()) all += (all.empty() ? "" : ", ") + n;
      throw core::UsageError("--metric " + m + ": expected one of " + all);
    }
  }
  // Runs that have not finished are not results (a running one has half a curve, a failed one
  // may have none): left out unless asked for, and counted.
  std::vector<const RunData*> runs;
  std::map<std::string, int> not_done;
  for (const RunData& run : all_runs) {
    const std::string& status = run.keys.at("status");
    if (status == "done" || options.all_runs) {
      runs.push_back(&run);
    } else {
      ++not_done[status];
      report.left_out.push_back(run.dir.string());
    }
  }
  if (!report.left_out.empty()) {
    std::string counts;
    for (const auto& [status, n] : not_done) {
      counts += fmt::format("{}{} {}", counts.empty() ? "" : ", ", n, status);
    }
    std::string dirs;
    for (size_t i = 0; i < report.left_out.size() && i < 3; ++i) {
      dirs += (i ? ", " : "") + report.left_out[i];
    }
    if (report.left_out.size() > 3) dirs += ", ...";
    report.group_note +=
        fmt::format("Left out {} of {} runs that are not done ({}: {}); --all-runs includes them. ",
                    report.left_out.size(), all_runs.size(), counts, dirs);
  }
  if (runs.empty()) {
    throw core::UsageError(fmt::format("no run to report: {}", report.group_note));
  }
  // One evaluation protocol for every run: the one asked for, or the runs' default.
  if (!report.options.eval_protocol.empty()) {
    if (!ParseEvalProtocol(report.options.eval_protocol)) {
      throw core::UsageError("--eval " + report.options.eval_protocol +
                             ": expected a protocol such as unseen_100ep_sampled_last "
                             "(<seeds>_<N>ep_<sampled|greedy|plans>_<checkpoint>, as in the "
                             "names of eval/*.csv)");
    }
  } else {
    std::map<std::string, int> defaults;
    for (const RunData* run : runs) ++defaults[run->default_eval];
    int most = 0;
    for (const auto& [name, n] : defaults) {
      if (n > most) most = n, report.options.eval_protocol = name;
    }
    if (defaults.size() > 1) {
      std::string all;
      for (const auto& [name, n] : defaults)
        all += fmt::format("{}{} ({} runs)", all.empty() ? "" : ", ", name, n);
      report.eval_note = "The runs' configs differ in their default evaluation (" + all +
                         "); the most common is used for every run (--eval chooses). ";
    }
  }
  {
    const std::string& chosen = report.options.eval_protocol;
    int have = 0, legacy = 0;
    for (const RunData* run : runs) {
      if (run->Eval(chosen) != nullptr)
        ++have;
      else if (run->legacy_evals > 0)
        ++legacy;
    }
    const std::optional<EvalProtocol> p = ParseEvalProtocol(chosen);
    report.eval_note += fmt::format(
        "Unseen columns: evaluation protocol {} ({}; each run's file with the most frames): "
        "{} of {} runs have one.",
        chosen, p ? p->Describe() : "?", have, runs.size());
    if (legacy > 0) {
      report.eval_note += fmt::format(
          " {} run(s) have only evaluation files from before protocols had their own names "
          "(eval/<seeds>_<frames>.csv), which are not used: run `mira eval` on them again.",
          legacy);
    }
  }
  // The config every reported run shares.
  {
    std::set<std::string> keys;
    for (const RunData* r : runs) {
      for (const auto& [k, v] : r->config) keys.insert(k);
    }
    for (const std::string& k : keys) {
      const std::string v = KeyValue(*runs.front(), k);
      bool same = v != kUnset;
      for (const RunData* r : runs) same = same && KeyValue(*r, k) == v;
      if (same && !IsRunOnly(k)) report.common[k] = v;
    }
  }
  std::map<std::string, Group> groups;
  if (options.by.empty()) {
    // By resolved config: one group per config (run-only keys aside).
    std::set<std::string> all_keys;
    for (const RunData* run : runs) {
      for (const auto& [k, v] : run->config) {
        if (!IsRunOnly(k)) all_keys.insert(k);
      }
    }
    std::map<std::string, std::vector<const RunData*>> by_config;
    for (const RunData* run : runs) {
      if (run->config.empty()) {
        throw FileError(core::RunFolder(run->dir).Config(),
                        "missing, so the run cannot be grouped by its config: name the "
                        "grouping keys with --by (e.g. --by method,env)");
      }
      // Over every key any run has, so a key only newer runs write (at its default) does not
      // split them from older ones.
      std::string signature;
      for (const std::string& k : all_keys) signature += k + '\x1f' + KeyValue(*run, k) + '\x1e';
      by_config[signature].push_back(run);
    }
    // Groups that share method and env are told apart by the config keys they differ in.
    std::map<std::string, std::vector<const std::vector<const RunData*>*>> clusters;
    for (const auto& [signature, members] : by_config) {
      const RunData& r = *members.front();
      clusters[r.keys.at("method") + "/" + r.keys.at("env")].push_back(&members);
    }
    for (const auto& [cluster_label, cluster] : clusters) {
      const std::string& base = cluster_label;  // a lambda below uses it (clang 14 cannot
                                                // capture a structured binding)
      std::vector<const RunData*> representatives;
      for (const auto* members : cluster) representatives.push_back(members->front());
      const auto diff = ConfigDifferences(representatives);
      // The compact label leaves out keys the group does not set and, where a section's kind
      // differs (shaping.xi.kind: adaptive vs step), that section's other keys; the full one
      // is used when the compact labels would not tell the groups apart.
      const auto label_of = [&](const RunData& r, bool compact) {
        std::string label = base;
        for (const auto& [k, values] : diff) {
          const std::string v = KeyValue(r, k);
          if (compact && v == kUnset) continue;
          const size_t dot = k.rfind('.');
          if (compact && dot != std::string::npos && k.substr(dot) != ".kind" &&
              diff.count(k.substr(0, dot) + ".kind") > 0) {
            continue;
          }
          label += " " + k + "=" + v;
        }
        return label;
      };
      std::set<std::string> compact_labels;
      for (const auto* members : cluster) compact_labels.insert(label_of(*members->front(), true));
      const bool compact = compact_labels.size() == cluster.size();
      for (const auto* members : cluster) {
        const std::string label = label_of(*members->front(), compact);
        Group& g = groups[label];
        g.label = label;
        g.keys = {{"group", label},
                  {"method", members->front()->keys.at("method")},
                  {"env", members->front()->keys.at("env")}};
        g.runs = *members;
      }
    }
    report.group_note += fmt::format(
        "Groups: runs whose resolved configs (config.yaml) agree in every key but {}; a label "
        "is method/env, followed by the config keys in which groups of the same method and env "
        "differ (--by names grouping keys instead).",
        [] {
          std::string all;
          for (const std::string& k : RunOnlyConfigKeys()) all += (all.empty() ? "" : ", ") + k;
          return all;
        }());
  } else {
    for (const RunData* run : runs) {
      std::string label;
      for (const std::string& k : options.by)
        label += (label.empty() ? "" : "/") + KeyValue(*run, k);
      Group& g = groups[label];
      g.label = label;
      for (const std::string& k : options.by) g.keys[k] = KeyValue(*run, k);
      g.runs.push_back(run);
    }
    std::string by;
    for (const std::string& k : options.by) by += (by.empty() ? "" : ",") + k;
    report.group_note += "Groups: by " + by + ", as asked.";
    for (const auto& [label, g] : groups) {
      const auto diff = ConfigDifferences(g.runs);
      if (!diff.empty()) {
        report.group_note += fmt::format(" Group {} averages runs whose configs differ in {}.",
                                         label, DescribeDifferences(diff, 4));
      }
    }
  }
  for (auto& [label, g] : groups) {
    for (const std::string& m : report.metrics) {
      MetricSummary s;
      s.total = static_cast<int>(g.runs.size());
      std::map<std::string, std::vector<double>> by_env;  // strata for the bootstrap
      for (const RunData* run : g.runs) {
        const double v = RunMetric(*run, m, report.options);
        if (std::isnan(v)) continue;
        s.values.push_back(v);
        by_env[run->keys.at("env")].push_back(v);
      }
      s.n = static_cast<int>(s.values.size());
      s.mean = Mean(s.values);
      s.std = StdDev(s.values);
      s.iqm = InterquartileMean(s.values);
      std::vector<std::vector<double>> strata;
      for (auto& [env, v] : by_env) strata.push_back(v);
      s.iqm_ci = BootstrapIqmInterval(strata, options.bootstrap, 0.95, options.seed);
      g.metrics[m] = std::move(s);
    }
    report.groups.push_back(std::move(g));
  }
  return report;
}

bool UsesEval(const Report& r) {
  return std::find(r.metrics.begin(), r.metrics.end(), "eval_return") != r.metrics.end() ||
         std::find(r.metrics.begin(), r.metrics.end(), "eval_success") != r.metrics.end();
}

std::string FormatMarkdown(const Report& r) {
  const double thr = r.options.threshold;
  std::string out;
  // Mean ± std over seeds.
  std::string head = "|";
  std::string rule = "|";
  // By config the label says it all; by keys, a column per key.
  const std::vector<std::string> columns =
      r.options.by.empty() ? std::vector<std::string>{"group"} : r.options.by;
  for (const std::string& k : columns) head += fmt::format(" {} |", k), rule += " --- |";
  head += " runs |";
  rule += " ---: |";
  for (const std::string& m : r.metrics) {
    head += fmt::format(" {} |", MetricTitle(m, thr));
    rule += " ---: |";
  }
  // One table: a row per group, a cell per metric.
  const auto table = [&](const std::string& title, const auto& cell) {
    out += fmt::format("{}\n\n{}\n{}\n", title, head, rule);
    for (const Group& g : r.groups) {
      std::string line = "|";
      for (const std::string& k : columns) line += fmt::format(" {} |", g.keys.at(k));
      line += fmt::format(" {} |", g.runs.size());
      for (const std::string& m : r.metrics) line += fmt::format(" {} |", cell(m, g.metrics.at(m)));
      out += line + "\n";
    }
  };
  table("Mean ± std over runs (n/N: runs with a value, where not all):",
        [](const std::string& m, const MetricSummary& s) {
          std::string cell = s.n == 0 ? "-" : Shown(m, s.mean);
          if (s.n > 1) cell += fmt::format(" ± {}", Shown(m, s.std));
          if (s.n != s.total) cell += fmt::format(" ({}/{})", s.n, s.total);
          return cell;
        });
  out += "\n";
  table("IQM [95% stratified-bootstrap interval]:",
        [](const std::string& m, const MetricSummary& s) {
          return s.n == 0 ? std::string("-")
                          : fmt::format("{} [{}, {}]", Shown(m, s.iqm), Shown(m, s.iqm_ci.low),
                                        Shown(m, s.iqm_ci.high));
        });
  out += "\n" + r.group_note + "\n";
  if (UsesEval(r)) out += "\n" + r.eval_note + "\n";
  return out;
}

std::string FormatCsv(const Report& r) {
  std::string out;
  const std::vector<std::string> columns = KeyColumns(r);
  for (const std::string& k : columns) out += core::CsvQuote(k) + ",";
  out += "metric,n,total,mean,std,iqm,iqm_low,iqm_high\n";
  for (const Group& g : r.groups) {
    for (const std::string& m : r.metrics) {
      const MetricSummary& s = g.metrics.at(m);
      for (const std::string& k : columns) out += core::CsvQuote(g.keys.at(k)) + ",";
      out += fmt::format("{},{},{},{},{},{},{},{}\n", m, s.n, s.total, core::CsvCell(s.mean),
                         core::CsvCell(s.std), core::CsvCell(s.iqm), core::CsvCell(s.iqm_ci.low),
                         core::CsvCell(s.iqm_ci.high));
    }
  }
  return out;
}

std::string FormatJson(const Report& r) {
  // NaN (no value) is null.
  const auto number = [](double v) { return std::isnan(v) ? json(nullptr) : json(v); };
  json doc;
  doc["group_note"] = r.group_note;
  doc["eval_note"] = r.eval_note;
  doc["eval_protocol"] = r.options.eval_protocol;
  doc["threshold"] = r.options.threshold;
  doc["return_threshold"] = r.options.return_threshold;
  doc["left_out"] = r.left_out;
  doc["common"] = r.common;
  doc["metrics"] = r.metrics;
  json groups = json::array();
  for (const Group& g : r.groups) {
    json one;
    one["label"] = g.label;
    one["keys"] = g.keys;
    json dirs = json::array();
    for (const RunData* run : g.runs) dirs.push_back(run->dir.string());
    one["runs"] = dirs;
    json metrics = json::object();
    for (const std::string& m : r.metrics) {
      const MetricSummary& s = g.metrics.at(m);
      json values = json::array();
      for (const double v : s.values) values.push_back(v);
      metrics[m] = {{"n", s.n},
                    {"total", s.total},
                    {"mean", number(s.mean)},
                    {"std", number(s.std)},
                    {"iqm", number(s.iqm)},
                    {"iqm_low", number(s.iqm_ci.low)},
                    {"iqm_high", number(s.iqm_ci.high)},
                    {"values", values}};
    }
    one["metrics"] = metrics;
    groups.push_back(one);
  }
  doc["groups"] = groups;
  return doc.dump(2) + "\n";
}

std::string FormatComparison(const Report& r, const std::string& a, const std::string& b) {
  const auto find = [&](const std::string& name) -> const Group& {
    const Group* hit = nullptr;
    int matches = 0;
    for (const Group& g : r.groups) {
      if (g.label == name) return g;
      if (g.label.rfind(name, 0) == 0) hit = &g, ++matches;
    }
    if (matches == 1) return *hit;
    std::string all;
    for (const Group& g : r.groups) all += (all.empty() ? "" : ", ") + g.label;
    throw core::UsageError("--compare " + name + ": " +
                           (matches > 1 ? "names several groups" : "names no group") +
                           " (groups: " + all + ")");
  };
  const Group& ga = find(a);
  const Group& gb = find(b);
  std::string out = fmt::format("Welch's t-test, {} vs {}:\n\n", ga.label, gb.label);
  out += fmt::format(
      "| metric | {} | {} | t | df | p | 95% interval of the difference |\n"
      "| --- | ---: | ---: | ---: | ---: | ---: | --- |\n",
      ga.label, gb.label);
  for (const std::string& m : r.metrics) {
    const MetricSummary& sa = ga.metrics.at(m);
    const MetricSummary& sb = gb.metrics.at(m);
    const WelchResult w = WelchTTest(sa.values, sb.values);
    const auto side = [&](const MetricSummary& s) {
      return s.n == 0 ? std::string("-")
                      : fmt::format("{} ± {} (n {})", Shown(m, s.mean), Shown(m, s.std), s.n);
    };
    const std::string ci = std::isnan(w.ci95.low) ? std::string("-")
                                                  : fmt::format("[{}, {}]", Shown(m, w.ci95.low),
                                                                Shown(m, w.ci95.high));
    out +=
        fmt::format("| {} | {} | {} | {} | {} | {} | {} |\n", MetricTitle(m, r.options.threshold),
                    side(sa), side(sb), Number(w.t, 2), Number(w.df, 1), PValue(w.p), ci);
  }
  // Frames to the threshold leave out the runs that never reached it, which hides the arm that
  // reached it more often; ranked with those runs last, every run counts.
  if (std::find(r.metrics.begin(), r.metrics.end(), "frames_to_success") != r.metrics.end()) {
    const MetricSummary& sa = ga.metrics.at("frames_to_success");
    const MetricSummary& sb = gb.metrics.at("frames_to_success");
    const auto censored = [](const MetricSummary& s) {
      std::vector<double> v = s.values;
      v.resize(static_cast<size_t>(s.total), INFINITY);
      return v;
    };
    const RankTestResult t = MannWhitneyTest(censored(sa), censored(sb));
    const std::string title = MetricTitle("frames_to_success", r.options.threshold);
    out += fmt::format(
        "\n{} with every run ranked (Mann-Whitney U test, two-sided, {}; a run that never reached "
        "the threshold ranks after every run that did, as in Gehan's test for runs censored at "
        "one budget):\n\n"
        "| metric | {} reached | {} reached | U | p |\n"
        "| --- | ---: | ---: | ---: | ---: |\n"
        "| {} | {} of {} | {} of {} | {} | {} |\n",
        title, t.exact ? "exact" : "normal approximation", ga.label, gb.label, title, sa.n,
        sa.total, sb.n, sb.total, Number(t.u, 1), PValue(t.p));
  }
  return out;
}

}  // namespace mira::report
