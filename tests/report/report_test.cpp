// mira report's reading of run folders and its metrics, on hand-written runs.
#include "mira/report/report.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <set>
#include <string>

#include "mira/core/error.h"
#include "support/process.h"

using namespace mira::report;
using mira::test::TempDir;
using mira::test::WriteText;

namespace {

// A run folder with meta.json and a progress.csv of (frames, return, success[, seconds,
// offline queries, online queries]) rows.
void WriteRun(const std::filesystem::path& dir, const std::string& method, int seed,
              const std::vector<std::vector<std::string>>& rows, bool llm = false,
              const std::string& status = "done") {
  WriteText(dir / "meta.json",
            "{\"format\": \"mira-meta-v1\", \"experiment\": \"x\", \"variant\": \"" + method +
                "\", \"method\": \"" + method + "\", \"env\": \"doorkey\", \"status\": \"" +
                status +
                "\", "
                "\"seeds\": {\"run\": " +
                std::to_string(seed) + "}}\n");
  std::string csv =
      "time/total_timesteps,rollout/ep_rew_mean,rollout/success_rate,time/time_elapsed";
  if (llm) csv += ",llm/queries_offline,llm/queries_online";
  csv += "\n";
  for (const auto& r : rows) {
    for (size_t i = 0; i < r.size(); ++i) csv += (i ? "," : "") + r[i];
    csv += "\n";
  }
  WriteText(dir / "progress.csv", csv);
}

const MetricSummary& Metric(const Report& r, const std::string& label, const std::string& m) {
  for (const Group& g : r.groups) {
    if (g.label == label) return g.metrics.at(m);
  }
  FAIL("no group " << label);
  throw std::logic_error("unreachable");
}

// `mira report DIR --by method --compare mira ppo`'s comparison.
std::string CompareMethods(const std::filesystem::path& dir) {
  std::vector<RunData> runs;
  for (const auto& d : FindRuns({dir.string()})) runs.push_back(LoadRun(d));
  ReportOptions o;
  o.by = {"method"};
  return FormatComparison(BuildReport(runs, o), "mira", "ppo");
}

// A run of `method` with a config.yaml that sets llm.online_budget (none for PPO) and threads.
void WriteConfiguredRun(const std::filesystem::path& dir, const std::string& method, int seed,
                        int budget, int threads, double final_return,
                        const std::string& status = "done", const std::string& train = "") {
  WriteRun(dir, method, seed, {{"1000", std::to_string(final_return), "0.5", "1"}}, false, status);
  std::string yaml = "experiment: x\nvariant: " + method + "\nseed: " + std::to_string(seed) +
                     "\nmethod: " + method + "\nthreads: " + std::to_string(threads) +
                     "\nenv:\n  name: doorkey\n  size: 8\nmodel:\n  conv_channels: [16, 32]\n" +
                     "train:\n  total_frames: 1000\n" + train;
  if (method == "mira") yaml += "llm:\n  online_budget: " + std::to_string(budget) + "\n";
  WriteText(dir / "config.yaml", yaml);
}

}  // namespace

TEST_CASE("report groups runs by their resolved config unless told, and leaves out runs not done",
          "[report]") {
  TempDir dir;
  // Two seeds of one config (thread counts differ: still one experiment), a third seed with
  // another online budget, PPO, and a seed still running.
  WriteConfiguredRun(dir / "m0", "mira", 0, 0, 1, 0.2);
  WriteConfiguredRun(dir / "m1", "mira", 1, 0, 2, 0.4);
  WriteConfiguredRun(dir / "m2", "mira", 2, 10, 1, 0.9);
  WriteConfiguredRun(dir / "p0", "ppo", 0, 0, 1, 0.1);
  WriteConfiguredRun(dir / "m3", "mira", 3, 0, 1, 0.0, "running");
  std::vector<RunData> runs;
  for (const auto& d : FindRuns({dir.path().string()})) runs.push_back(LoadRun(d));
  REQUIRE(runs.size() == 5);
  CHECK(runs[0].config.at("model.conv_channels") == "[16, 32]");
  CHECK(runs[0].config.at("env.size") == "8");

  ReportOptions o;
  const Report r = BuildReport(runs, o);
  REQUIRE(r.groups.size() == 3);
  CHECK(Metric(r, "mira/doorkey llm.online_budget=0", "final_return").mean == Approx(0.3));
  CHECK(Metric(r, "mira/doorkey llm.online_budget=0", "final_return").total == 2);
  CHECK(Metric(r, "mira/doorkey llm.online_budget=10", "final_return").mean == Approx(0.9));
  CHECK(Metric(r, "ppo/doorkey", "final_return").mean == Approx(0.1));
  REQUIRE(r.left_out.size() == 1);
  CHECK_THAT(r.left_out[0], Catch::Contains("m3"));
  CHECK_THAT(r.group_note, Catch::Contains("Left out 1 of 5 runs that are not done (1 running"));
  CHECK(r.common.at("env.size") == "8");
  CHECK(r.common.count("threads") == 0);  // run-only, and it differs
  CHECK(r.common.count("llm.online_budget") == 0);
  const std::string md = FormatMarkdown(r);
  CHECK_THAT(md, Catch::Contains("| group | runs |") &&
                     Catch::Contains("| mira/doorkey llm.online_budget=10 | 1 |") &&
                     Catch::Contains("agree in every key but seed, threads"));
  CHECK(mira::test::Lines(FormatCsv(r)).at(0).rfind("group,method,env,metric,", 0) == 0);
  const std::string json = FormatJson(r);
  CHECK_THAT(json, Catch::Contains("\"label\": \"ppo/doorkey\"") &&
                       Catch::Contains((dir / "p0").string()));
  // A unique start of a label names its group for --compare; an ambiguous one is refused.
  CHECK_THAT(FormatComparison(r, "mira/doorkey llm.online_budget=1", "ppo"),
             Catch::Contains("Welch's t-test, mira/doorkey llm.online_budget=10 vs ppo/doorkey"));
  CHECK_THROWS_AS(FormatComparison(r, "mira", "ppo"), mira::core::UsageError);

  // --all-runs: the running seed joins its config's group.
  o.all_runs = true;
  CHECK(Metric(BuildReport(runs, o), "mira/doorkey llm.online_budget=0", "final_return").total ==
        3);
  o.all_runs = false;

  // Grouping keys as asked: the group says which config keys its runs differ in.
  o.by = {"method"};
  const Report by_method = BuildReport(runs, o);
  CHECK(Metric(by_method, "mira", "final_return").mean == Approx(0.5));
  CHECK_THAT(by_method.group_note,
             Catch::Contains("Group mira averages runs whose configs differ in "
                             "llm.online_budget (0, 10)"));
  CHECK_THAT(by_method.group_note, !Catch::Contains("Group ppo"));
  // A config key groups too; a run without it has "(unset)".
  o.by = {"llm.online_budget"};
  const Report by_budget = BuildReport(runs, o);
  CHECK(Metric(by_budget, "0", "final_return").total == 2);
  CHECK(Metric(by_budget, "(unset)", "final_return").total == 1);
  o.by = {"llm.online_budgte"};
  try {
    BuildReport(runs, o);
    FAIL("a misspelled grouping key was accepted");
  } catch (const mira::core::UsageError& e) {
    CHECK_THAT(e.what(), Catch::Contains("did you mean llm.online_budget?"));
  }
  // Without config.yaml a run cannot be grouped by config: said, naming the file.
  std::filesystem::remove(dir / "p0" / "config.yaml");
  runs.clear();
  for (const auto& d : FindRuns({dir.path().string()})) runs.push_back(LoadRun(d));
  o.by = {};
  try {
    BuildReport(runs, o);
    FAIL("a run without config.yaml was grouped by config");
  } catch (const mira::core::RuntimeError& e) {
    CHECK_THAT(e.what(), Catch::Contains("p0/config.yaml: missing") && Catch::Contains("--by"));
  }
  o.by = {"method"};
  CHECK(BuildReport(runs, o).groups.size() == 2);
}

TEST_CASE("a key newer runs write at its default does not split them from older runs", "[report]") {
  TempDir dir;
  WriteConfiguredRun(dir / "old", "mira", 0, 0, 1, 0.2);
  // The newer run's config.yaml holds a key (at the schema's default) the older one predates.
  WriteConfiguredRun(dir / "new", "mira", 1, 0, 1, 0.4, "done", "  tensorboard: true\n");
  WriteConfiguredRun(dir / "off", "mira", 2, 0, 1, 0.9, "done", "  tensorboard: false\n");
  std::vector<RunData> runs;
  for (const auto& d : FindRuns({dir.path().string()})) runs.push_back(LoadRun(d));
  const Report r = BuildReport(runs, ReportOptions{});
  REQUIRE(r.groups.size() == 2);
  CHECK(Metric(r, "mira/doorkey train.tensorboard=true", "final_return").total == 2);
  CHECK(Metric(r, "mira/doorkey train.tensorboard=false", "final_return").total == 1);
}

TEST_CASE("a run recorded under a key's former name groups with runs under its new name",
          "[report]") {
  TempDir dir;
  const auto write = [&](const std::string& name, int seed, const std::string& env) {
    WriteConfiguredRun(dir / name, "ppo", seed, 0, 1, 0.5);
    WriteText(dir / name / "config.yaml",
              "experiment: x\nvariant: ppo\nseed: " + std::to_string(seed) +
                  "\nmethod: ppo\nthreads: 1\nenv:\n  name: redball\n" + env);
  };
  write("old", 0, "  num_dists: 7\n");  // before env.num_dists became env.num_distractors
  write("new", 1, "  num_distractors: 7\n");
  write("fewer", 2, "  num_distractors: 3\n");
  std::vector<RunData> runs;
  for (const auto& d : FindRuns({dir.path().string()})) runs.push_back(LoadRun(d));
  const Report r = BuildReport(runs, ReportOptions{});
  REQUIRE(r.groups.size() == 2);
  CHECK(Metric(r, "ppo/doorkey env.num_distractors=7", "final_return").total == 2);
  CHECK(Metric(r, "ppo/doorkey env.num_distractors=3", "final_return").total == 1);
}

TEST_CASE("report labels name a section by its kind where kinds differ, and stay distinct",
          "[report]") {
  TempDir dir;
  const auto write = [&](const std::string& name, int seed, const std::string& xi) {
    WriteRun(dir / name, "mira", seed, {{"1000", "0.5", "0.5", "1"}});
    WriteText(dir / name / "config.yaml",
              "experiment: x\nmethod: mira\nseed: " + std::to_string(seed) +
                  "\nenv:\n  name: doorkey\nshaping:\n  xi:\n" + xi);
  };
  write("a", 0, "    kind: adaptive\n    start: 0.25\n    success_target: 0.9\n");
  write("b", 0, "    kind: step\n    values: [0.25, 0]\n    boundaries: [0.4]\n");
  std::vector<RunData> runs;
  for (const auto& d : FindRuns({dir.path().string()})) runs.push_back(LoadRun(d));
  const Report r = BuildReport(runs, ReportOptions{});
  REQUIRE(r.groups.size() == 2);
  CHECK(r.groups[0].label == "mira/doorkey shaping.xi.kind=adaptive");
  CHECK(r.groups[1].label == "mira/doorkey shaping.xi.kind=step");
  // A third group of one of those kinds: the kind alone no longer tells them apart.
  write("c", 0, "    kind: step\n    values: [0.1, 0]\n    boundaries: [0.4]\n");
  runs.clear();
  for (const auto& d : FindRuns({dir.path().string()})) runs.push_back(LoadRun(d));
  const Report three = BuildReport(runs, ReportOptions{});
  REQUIRE(three.groups.size() == 3);
  std::set<std::string> labels;
  for (const Group& g : three.groups) labels.insert(g.label);
  CHECK(labels.size() == 3);
  CHECK(labels.count("mira/doorkey shaping.xi.boundaries=[0.4] shaping.xi.kind=step "
                     "shaping.xi.start=(unset) shaping.xi.success_target=(unset) "
                     "shaping.xi.values=[0.1, 0]") == 1);
}

TEST_CASE("report's unseen columns use one evaluation protocol, never a mix", "[report]") {
  TempDir dir;
  const std::string header = "episode,level,return,length,success,terminated,truncated\n";
  WriteRun(dir / "a0", "ppo", 0, {{"1000", "0.1", "0.2", "1"}});
  WriteRun(dir / "a1", "ppo", 1, {{"1000", "0.1", "0.2", "1"}});
  // a0: the default protocol (100 sampled episodes, last checkpoint) and, later, a greedy one.
  WriteText(dir / "a0/eval/unseen_100ep_sampled_last_1000.csv", header + "1,5,0.4,9,1,1,0\n");
  WriteText(dir / "a0/eval/unseen_20ep_greedy_last_1000.csv", header + "1,5,0.9,9,1,1,0\n");
  WriteText(dir / "a0/eval/unseen_20ep_greedy_best_1000.csv", header + "1,5,0.7,9,1,1,0\n");
  // a1: only the greedy one, and a file of an older build whose protocol is unknown.
  WriteText(dir / "a1/eval/unseen_20ep_greedy_last_1000.csv", header + "1,5,0.8,9,1,1,0\n");
  WriteText(dir / "a1/eval/unseen_1000.csv", header + "1,5,0.1,9,1,1,0\n");
  std::vector<RunData> runs;
  for (const auto& d : FindRuns({dir.path().string()})) runs.push_back(LoadRun(d));
  REQUIRE(runs.size() == 2);
  CHECK(runs[0].default_eval == "unseen_100ep_sampled_last");
  ReportOptions o;
  o.by = {"method"};
  o.metrics = {"eval_return"};
  const Report r = BuildReport(runs, o);
  const MetricSummary& def = Metric(r, "ppo", "eval_return");
  CHECK(def.n == 1);  // a1 has no evaluation under the default protocol: not filled from another
  CHECK(def.mean == Approx(0.4));
  CHECK_THAT(FormatMarkdown(r),
             Catch::Contains("evaluation protocol unseen_100ep_sampled_last (unseen levels, 100 "
                             "episodes, sampled actions, last checkpoint") &&
                 Catch::Contains("1 of 2 runs have one") &&
                 Catch::Contains("1 run(s) have only evaluation files from before"));
  o.eval_protocol = "unseen_20ep_greedy_last";
  const Report greedy = BuildReport(runs, o);
  CHECK(Metric(greedy, "ppo", "eval_return").n == 2);
  CHECK(Metric(greedy, "ppo", "eval_return").mean == Approx(0.85));
  o.eval_protocol = "unseen_20";
  CHECK_THROWS_AS(BuildReport(runs, o), mira::core::UsageError);

  // Protocol names read back; the default follows the config.
  const auto p = ParseEvalProtocol("3-5_6ep_greedy_best");
  REQUIRE(p);
  CHECK(p->seeds == "3-5");
  CHECK(p->episodes == 6);
  CHECK(p->FileName(4096) == "3-5_6ep_greedy_best_4096.csv");
  CHECK_FALSE(ParseEvalProtocol("unseen_0ep_greedy_last"));
  CHECK_FALSE(ParseEvalProtocol("unseen_5ep_lucky_last"));
  CHECK(DefaultEvalProtocol("sole_llm", 100, false).Name() == "unseen_100ep_plans_last");
  CHECK(DefaultEvalProtocol("ppo", 50, true).Name() == "unseen_50ep_greedy_last");
}

TEST_CASE("report metrics read the rows the way the paper defines them", "[report]") {
  TempDir dir;
  // Seed 0 reaches 90% success at 2000 frames (return 0.8 then) and ends at 0.9 return.
  WriteRun(dir / "a0", "mira", 0,
           {{"1000", "0.1", "0.2", "1.5", "7", "0"},
            {"2000", "0.8", "0.95", "3.0", "7", "2"},
            {"3000", "0.9", "1", "4.5", "7", "3"}},
           true);
  // Seed 1 never reaches 90% (empty cells before its first episode).
  WriteRun(dir / "a1", "mira", 1,
           {{"1000", "", "", "1", "7", "0"}, {"3000", "0.3", "0.5", "2", "7", "3"}}, true);
  WriteRun(dir / "b0", "ppo", 0, {{"1000", "0.0", "0.0", "1"}, {"3000", "0.1", "0.2", "2"}});
  WriteText(dir / "a0" / "eval" / "unseen_100ep_sampled_last_2000.csv",
            "episode,level,return,length,success,terminated,truncated\n1,5,0.5,9,1,1,0\n");
  WriteText(dir / "a0" / "eval" / "unseen_100ep_sampled_last_3000.csv",
            "episode,level,return,length,success,terminated,truncated\n1,5,0.9,9,1,1,0\n"
            "2,6,0,300,0,0,1\n");
  std::vector<RunData> runs;
  for (const auto& d : FindRuns({dir.path().string()})) runs.push_back(LoadRun(d));
  REQUIRE(runs.size() == 3);
  ReportOptions o;
  o.by = {"method"};
  const Report r = BuildReport(runs, o);
  REQUIRE(r.groups.size() == 2);
  CHECK(Metric(r, "mira", "final_return").mean == Approx(0.6));
  CHECK(Metric(r, "mira", "final_return").std == Approx(std::sqrt(0.18)));
  const MetricSummary& frames = Metric(r, "mira", "frames_to_success");
  CHECK(frames.n == 1);
  CHECK(frames.total == 2);
  CHECK(frames.mean == 2000);
  CHECK(Metric(r, "mira", "sr90_return").mean == Approx(0.8));
  o.return_threshold = 0.25;
  CHECK(RunMetric(runs[0], "time_to_return", o) == Approx(3.0));
  CHECK(RunMetric(runs[1], "time_to_return", o) == Approx(2.0));
  CHECK(RunMetric(runs[0], "iteration_time", o) == Approx(1.5));  // 4.5 s over 3 rows
  CHECK(RunMetric(runs[1], "iteration_time", o) == Approx(1.0));
  CHECK(Metric(r, "mira", "queries").mean == Approx(10.0));
  CHECK(RunMetric(runs[0], "return_per_query", o) == Approx(0.09));
  CHECK(std::isnan(RunMetric(runs[2], "return_per_query", o)));  // PPO asks nothing
  CHECK(Metric(r, "ppo", "queries").mean == 0.0);
  // The latest unseen evaluation of the default protocol counts.
  CHECK(RunMetric(runs[0], "eval_return", o) == Approx(0.45));
  CHECK(RunMetric(runs[0], "eval_success", o) == Approx(0.5));
  CHECK(std::isnan(RunMetric(runs[1], "eval_return", o)));
  // Markdown shows reached counts; CSV one row per group and metric.
  const std::string md = FormatMarkdown(r);
  CHECK(md.find("| mira | 2 |") != std::string::npos);
  CHECK(md.find("2k (1/2)") != std::string::npos);  // frames in thousands
  CHECK(md.find("frames to 90% success") != std::string::npos);
  const std::string csv = FormatCsv(r);
  CHECK(csv.find("mira,final_return,2,2,0.6,") != std::string::npos);
  const auto lines = mira::test::Lines(csv);
  CHECK(lines.size() == 1 + 2 * MetricNames().size());
  // Welch's t-test between the groups.
  const std::string cmp = FormatComparison(r, "mira", "ppo");
  CHECK(cmp.find("Welch's t-test, mira vs ppo") != std::string::npos);
  CHECK(cmp.find("| final return | 0.600 ± 0.424 (n 2) | 0.100 ± 0.000 (n 1) |") !=
        std::string::npos);
  // A difference of frame counts below zero reads as frames too (it printed -596069).
  CHECK(mira::report::FormatFrames(-596069) == "-596k");
  CHECK(mira::report::FormatFrames(1.25e6) == "1.25M");
  CHECK_THROWS_AS(FormatComparison(r, "mira", "sac"), mira::core::UsageError);
}

TEST_CASE("a tiny p-value is printed with its magnitude, not as 0.000", "[report]") {
  TempDir dir;
  const char* high[] = {"0.90", "0.92", "0.94"};
  const char* low[] = {"0.00", "0.01", "0.02"};
  for (int seed = 0; seed < 3; ++seed) {
    WriteRun(dir / ("a" + std::to_string(seed)), "mira", seed, {{"1000", high[seed], "1", "1"}});
    WriteRun(dir / ("b" + std::to_string(seed)), "ppo", seed, {{"1000", low[seed], "0", "1"}});
  }
  const std::string cmp = CompareMethods(dir.path());
  INFO(cmp);
  // Means 0.92 and 0.01, t about 70 on about 3 degrees of freedom: p is of the order of 1e-5,
  // printed with two significant digits.
  const size_t row = cmp.find("| final return |");
  REQUIRE(row != std::string::npos);
  const std::string line = cmp.substr(row, cmp.find('\n', row) - row);
  std::vector<std::string> cells;
  for (size_t at = 0, next; (next = line.find('|', at + 1)) != std::string::npos; at = next) {
    cells.push_back(line.substr(at + 1, next - at - 1));
  }
  REQUIRE(cells.size() == 7);  // metric, mira, ppo, t, df, p, interval
  const std::string p_cell = cells[5].substr(1, cells[5].size() - 2);
  INFO("p: " << p_cell);
  CHECK(p_cell.size() == 7);  // d.de-NN
  CHECK(p_cell.find("e-0") == 3);
  CHECK(std::stod(p_cell) > 0.0);
  CHECK(std::stod(p_cell) < 0.001);
  CHECK_THAT(line, !Catch::Contains("| 0.000 |"));
}

TEST_CASE("frames to success are also compared with the runs that never reached it ranked last",
          "[report]") {
  TempDir dir;
  // mira reaches 90% at 1k, 2k, 3k and 4k frames; ppo once, at 3.5k, and three times never.
  for (int seed = 0; seed < 4; ++seed) {
    const std::string at = std::to_string(1000 * (seed + 1));
    WriteRun(dir / ("a" + std::to_string(seed)), "mira", seed,
             {{"500", "0.1", "0.5", "1"}, {at, "0.9", "0.95", "2"}, {"9000", "0.9", "0.95", "3"}});
    const std::string reached = seed == 0 ? "0.95" : "0.5";
    WriteRun(dir / ("b" + std::to_string(seed)), "ppo", seed,
             {{"3500", "0.5", reached, "1"}, {"9000", "0.5", "0.5", "2"}});
  }
  const std::string cmp = CompareMethods(dir.path());
  INFO(cmp);
  // Pooled order: 1k 2k 3k (mira) 3.5k (ppo) 4k (mira), then ppo's three unreached runs: mira
  // wins none of 16 pairs but the 4k one against ppo's 3.5k, U = 1; of the C(8 4) = 70 splits,
  // rank sums 10, 11 (and their mirrors 26, 25) are as far from 18: 4 of 70.
  CHECK_THAT(cmp, Catch::Contains("| frames to 90% success | 4 of 4 | 1 of 4 | 1.0 | 0.057 |"));
  CHECK_THAT(cmp, Catch::Contains("exact"));
}

TEST_CASE("report refuses what is not a run, naming the file", "[report]") {
  TempDir dir;
  const auto error = [&](const std::filesystem::path& run) {
    try {
      LoadRun(run);
    } catch (const mira::core::RuntimeError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  WriteText(dir / "empty" / "x.txt", "");
  CHECK(error(dir / "empty").find("no meta.json") != std::string::npos);
  WriteRun(dir / "bad", "ppo", 0, {{"1000", "0.0", "0.0", "1"}});
  WriteText(dir / "bad" / "progress.csv",
            "time/total_timesteps,rollout/ep_rew_mean,rollout/success_rate\n1,2\n");
  CHECK(error(dir / "bad").find("progress.csv: line 2: 2 cells, the header has 3") !=
        std::string::npos);
  WriteText(dir / "bad" / "meta.json", "{\"method\": 3}");
  CHECK(error(dir / "bad").find("meta.json: no string \"experiment\"") != std::string::npos);
  WriteText(dir / "bad" / "meta.json", std::string(100, '['));
  CHECK(error(dir / "bad").find("nested too deeply") != std::string::npos);
  CHECK_THROWS_AS(FindRuns({(dir / "nowhere").string()}), mira::core::UsageError);
  CHECK_THROWS_AS(FindRuns({(dir / "nothing*").string()}), mira::core::UsageError);
  ReportOptions o;
  o.by = {"colour"};
  CHECK_THROWS_AS(BuildReport({}, o), mira::core::UsageError);
  o.by = {"method"};
  o.metrics = {"final_reward"};
  CHECK_THROWS_AS(BuildReport({}, o), mira::core::UsageError);
}

TEST_CASE("runs found through globs and folders are each counted once", "[report]") {
  TempDir dir;
  WriteRun(dir / "runs" / "x" / "ppo" / "seed0", "ppo", 0, {{"1", "0", "0", "1"}});
  WriteRun(dir / "runs" / "x" / "ppo" / "seed1", "ppo", 1, {{"1", "0", "0", "1"}});
  std::filesystem::create_directory_symlink(dir / "runs" / "x" / "ppo" / "seed1",
                                            dir / "runs" / "latest");
  const auto runs = FindRuns({(dir / "runs").string(), (dir / "runs/x/*/seed*").string(),
                              (dir / "runs" / "latest").string()});
  CHECK(runs.size() == 2);
}
