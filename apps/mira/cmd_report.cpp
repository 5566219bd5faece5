// mira report: tables over seeds from run folders (lib/mira/report), in markdown or CSV, with
// Welch's t-test between two groups.
#include <cstdio>
#include <memory>
#include <sstream>

#include "cli.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/report/report.h"

namespace mira::app {
namespace {

struct ReportArgs {
  std::vector<std::string> runs;
  std::string by;  // "" = by resolved config
  bool all_runs = false;
  std::vector<std::string> metrics;
  std::string format = "md";
  std::vector<std::string> compare;
  double threshold = 0.9;
  double return_threshold = 0.5;
  std::string eval;
  std::string out;
};

std::vector<std::string> SplitCommas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string part;
  while (std::getline(in, part, ',')) {
    if (!part.empty()) out.push_back(part);
  }
  return out;
}

int RunReport(const ReportArgs& a) {
  report::ReportOptions o;
  o.by = SplitCommas(a.by);
  o.all_runs = a.all_runs;
  for (const std::string& m : a.metrics) {
    for (const std::string& one : SplitCommas(m)) o.metrics.push_back(one);
  }
  o.threshold = a.threshold;
  o.return_threshold = a.return_threshold;
  o.eval_protocol = a.eval;
  std::vector<report::RunData> runs;
  for (const auto& dir : report::FindRuns(a.runs)) runs.push_back(report::LoadRun(dir));
  const report::Report r = report::BuildReport(runs, o);
  std::string text = a.format == "csv"    ? report::FormatCsv(r)
                     : a.format == "json" ? report::FormatJson(r)
                                          : report::FormatMarkdown(r);
  // A CSV has no room for prose: how runs were grouped and which evaluation the unseen columns
  // use go to stderr.
  if (a.format == "csv") {
    std::fprintf(stderr, "%s\n", r.group_note.c_str());
    if (report::UsesEval(r)) std::fprintf(stderr, "%s\n", r.eval_note.c_str());
  }
  if (a.compare.size() == 2) {
    text += "\n" + report::FormatComparison(r, a.compare[0], a.compare[1]);
  }
  if (a.out.empty()) {
    std::fwrite(text.data(), 1, text.size(), stdout);
  } else {
    core::WriteFileAtomic(a.out, text);
    std::fprintf(stderr, "wrote %s (%zu runs, %zu groups)\n", a.out.c_str(), runs.size(),
                 r.groups.size());
  }
  return kExitOk;
}

}  // namespace

void RegisterReport(CLI::App& app, const GlobalOptions&, VerbRun& run) {
  auto args = std::make_shared<ReportArgs>();
  CLI::App* cmd = app.add_subcommand(
      "report",
      "Tables over seeds from run folders: mean ± std, IQM with a bootstrap interval, "
      "frames to a success rate, SR90Return, queries, return per query");
  cmd->add_option("runs", args->runs,
                  "Run folders, folders holding runs, or glob patterns (runs/doorkey/*/seed*)")
      ->required();
  cmd->add_option("--by", args->by,
                  "Grouping keys, comma-separated: experiment, variant, method, env, seed, "
                  "status, or config keys such as llm.online_budget (default: by resolved "
                  "config, runs whose config.yaml agree in everything but the seed and thread "
                  "count)");
  cmd->add_flag("--all-runs", args->all_runs,
                "Also report runs that are not done (running, interrupted, failed)");
  cmd->add_option("--metric", args->metrics,
                  "Metrics to report (repeatable or comma-separated; default all): final_return, "
                  "final_success, frames_to_success, sr90_return, time_to_return, queries, "
                  "return_per_query, eval_return, eval_success");
  cmd->add_option("--format", args->format,
                  "md, csv, or json (groups with their run folders and every metric's summary)")
      ->check(CLI::IsMember({"md", "csv", "json"}))
      ->capture_default_str();
  cmd->add_option("--compare", args->compare,
                  "Two group labels as the table prints them (e.g. mira/doorkey ppo/doorkey), or a "
                  "unique start of each: "
                  "Welch's t-test of every metric")
      ->expected(2);
  cmd->add_option("--threshold", args->threshold,
                  "Success rate for frames_to_success and sr90_return")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--return-threshold", args->return_threshold, "Return for time_to_return")
      ->capture_default_str();
  cmd->add_option("--eval", args->eval,
                  "Evaluation protocol of the unseen columns, as eval/*.csv names it, e.g. "
                  "unseen_20ep_greedy_last (default: the one a plain `mira eval --seeds unseen` "
                  "writes for these runs); one protocol for every run, never a mix");
  cmd->add_option("-o,--output", args->out, "Write here (atomically) instead of stdout");
  cmd->callback([args, &run] { run = [args] { return RunReport(*args); }; });
}

}  // namespace mira::app
