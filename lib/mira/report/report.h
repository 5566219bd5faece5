// `mira report`: run folders turned into tables over seeds. Each run gives one number per
// metric (final return, frames to a success threshold, SR90Return, queries, return per query,
// unseen-level return, ...); runs are grouped (by default: runs whose resolved configs agree in
// everything but the seed; or by keys the user names) and each group reports mean ± std, the IQM
// with a stratified-bootstrap 95% interval, and how many runs reached a threshold; two groups can
// be compared with Welch's t-test. Runs that have not finished are left out unless asked for.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "mira/report/stats.h"

namespace mira::report {

// How an evaluation was played: which levels, how many episodes, how actions were chosen and
// from which checkpoint. `mira eval` writes each protocol to its own file,
// eval/<seeds>_<episodes>ep_<mode>_<checkpoint>_<frames>.csv, e.g.
// eval/unseen_100ep_sampled_last_1000448.csv.
struct EvalProtocol {
  std::string seeds = "unseen";     // unseen, train or A-B
  int64_t episodes = 100;           // episodes played
  std::string mode = "sampled";     // sampled, greedy, or plans (sole_llm: the LLM's plans)
  std::string checkpoint = "last";  // last, best, or file-<stem>-<hash> for a checkpoint file
  // "unseen_100ep_sampled_last".
  std::string Name() const;
  // "unseen levels, 100 episodes, sampled actions, last checkpoint".
  std::string Describe() const;
  // The file name for an evaluation at `frames` training frames.
  std::string FileName(int64_t frames) const;
};
// Reads a protocol name ("unseen_100ep_sampled_last"); nullopt when it is not one.
std::optional<EvalProtocol> ParseEvalProtocol(const std::string& name);
// What a plain `mira eval --seeds unseen` plays for a run of `method` (eval.episodes,
// eval.greedy).
EvalProtocol DefaultEvalProtocol(const std::string& method, int64_t episodes, bool greedy);

// One evaluation file of a run.
struct EvalResult {
  std::string protocol;  // EvalProtocol::Name()
  int64_t frames = 0;    // training frames of the checkpoint evaluated
  std::filesystem::path file;
  int episodes = 0;
  double mean_return = 0.0, success = 0.0;
};

// One run folder as the report reads it.
struct RunData {
  std::filesystem::path dir;
  std::map<std::string, std::string> keys;  // experiment, variant, method, env, seed, status
  // config.yaml flattened to dotted keys ("ppo.learning_rate" -> "0.00025"; sequences in YAML
  // flow style); empty when the run has no config.yaml.
  std::map<std::string, std::string> config;
  std::vector<std::string> columns;       // progress.csv header
  std::vector<std::vector<double>> rows;  // progress.csv rows (NaN for empty cells)
  std::vector<EvalResult> evals;          // every eval/<protocol>_<frames>.csv
  std::string default_eval;               // the protocol `mira eval --seeds unseen` writes
  int legacy_evals = 0;                   // eval/<seeds>_<frames>.csv of older builds (unused)
  // The evaluation under `protocol` with the most frames, or nullptr.
  const EvalResult* Eval(const std::string& protocol) const;
  // The column's index, or -1.
  int Column(const std::string& name) const;
};

// Reads a run folder (meta.json, progress.csv, eval/); throws core::RuntimeError naming the
// file and what is wrong.
RunData LoadRun(const std::filesystem::path& dir);

// The run folders `patterns` name: a run folder (it holds meta.json), a folder searched for
// run folders below it, or a glob pattern of either (`runs/doorkey/*/seed*`). Sorted, each once;
// a pattern that names nothing is an error.
std::vector<std::filesystem::path> FindRuns(const std::vector<std::string>& patterns);

// The metrics a report knows, in their default order.
const std::vector<std::string>& MetricNames();
// One word or two on what a metric is, for table headers.
std::string MetricTitle(const std::string& metric, double threshold);
// Frames as the tables show them: 632k, 1.25M, -596k (a difference), "-" for none.
std::string FormatFrames(double frames);

// The config keys that do not make two runs different experiments: the seed, the thread count
// and how often files are written.
const std::vector<std::string>& RunOnlyConfigKeys();

struct ReportOptions {
  // Grouping keys: run keys (experiment, variant, method, env, seed, status) or config keys
  // (llm.online_budget). Empty = by resolved config: runs whose config.yaml agree in every key
  // but RunOnlyConfigKeys() form a group.
  std::vector<std::string> by;
  bool all_runs = false;             // also runs that are not done (running, interrupted, failed)
  std::vector<std::string> metrics;  // empty = MetricNames()
  double threshold = 0.9;            // success rate for frames_to_success and sr90_return
  double return_threshold = 0.5;     // return for time_to_return
  // The evaluation protocol of eval_return and eval_success (a name such as
  // "unseen_20ep_greedy_last"); "" = the one a default `mira eval --seeds unseen` writes for
  // these runs (the most common when their configs differ). One protocol for every run.
  std::string eval_protocol;
  int bootstrap = 2000;  // bootstrap resamples for the IQM interval
  uint64_t seed = 0;     // bootstrap stream
};

// The value of `metric` for one run; NaN when the run has none (e.g. never reached the
// threshold, asked no LLM queries for return per query, or has no evaluation under
// options.eval_protocol; "" there = the run's own default protocol).
double RunMetric(const RunData& run, const std::string& metric, const ReportOptions& options);

struct MetricSummary {
  int n = 0;      // runs with a value
  int total = 0;  // runs in the group
  double mean = 0.0, std = 0.0, iqm = 0.0;
  Interval iqm_ci;  // stratified over the group's envs
  std::vector<double> values;
};

struct Group {
  // By keys: their values joined by '/'. By config: method/env, followed by "key=value" for
  // each config key in which this group differs from another group of the same method and env.
  std::string label;
  std::map<std::string, std::string> keys;  // the columns of the tables (KeyColumns)
  std::vector<const RunData*> runs;
  std::map<std::string, MetricSummary> metrics;
};

struct Report {
  ReportOptions options;  // eval_protocol resolved: the protocol the unseen columns use
  std::string eval_note;  // which protocol the unseen columns use, and how many runs have it
  // How the runs were grouped, the runs left out (not done), and groups under --by whose runs'
  // configs differ (named with the keys that differ).
  std::string group_note;
  std::vector<std::string> left_out;  // run folders not reported (not done)
  // Config values every reported run shares (experiment, env.name, env.size, ...).
  std::map<std::string, std::string> common;
  std::vector<std::string> metrics;
  std::vector<Group> groups;  // in label order
};

// The key columns of the tables: options.by, or {"group", "method", "env"} by config.
std::vector<std::string> KeyColumns(const Report& report);

// Groups `runs` and summarises every metric; throws core::UsageError for an unknown key or
// metric, core::RuntimeError for a run without config.yaml when grouping by config.
Report BuildReport(const std::vector<RunData>& runs, const ReportOptions& options);

// A markdown document: one table of mean ± std (with runs reached where some did not), one of
// IQM [95% interval].
std::string FormatMarkdown(const Report& report);
// True when the report's metrics include the unseen-level columns (eval_return, eval_success).
bool UsesEval(const Report& report);
// One CSV row per group and metric: group keys, metric, n, total, mean, std, iqm, iqm_low,
// iqm_high.
std::string FormatCsv(const Report& report);

// The report as JSON: the notes, the common config, and per group its label, keys, run folders
// and every metric's summary (what scripts/plot draws from).
std::string FormatJson(const Report& report);

// Welch's t-test of every metric between groups `a` and `b` (labels, or a unique prefix of
// one); a markdown table as the paper's appendix prints it. Throws core::UsageError for a
// label that names no group.
std::string FormatComparison(const Report& report, const std::string& a, const std::string& b);

}  // namespace mira::report
