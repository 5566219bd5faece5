// method: mira through the real binary: with ξ = 0 and η = 1 it is PPO row for row; with ξ > 0 the
// memory graph shapes the advantages within ξ ≤ δ·η; runs are deterministic, resume exactly after
// SIGKILL, snapshot their graph, and refuse bad shaping and memory settings naming the key.

#include <algorithm>
#include <catch2/catch.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>

#include "mira/core/csv.h"
#include "support/process.h"
#include "support/tiny_config.h"

namespace fs = std::filesystem;
using mira::test::Csv;
using mira::test::Lines;
using mira::test::ProgressWithoutTimes;
using mira::test::ReadCsv;
using mira::test::ReadText;
using mira::test::RunMira;
using mira::test::RunMiraAndKill;
using mira::test::TempDir;
using mira::test::WriteText;
using nlohmann::json;

namespace {

// DoorKey-5x5, symbolic, 8 iterations of 512 frames: shared by the PPO and MIRA configs.
std::string Common(const std::string& method) {
  return mira::test::TinyConfig{
      .experiment = "tinymira", .method = method, .obs = "symbolic", .eval_episodes = 10}
      .Yaml();
}

std::string PpoConfig() { return Common("ppo"); }

// A MIRA config starting from prior.json (beside the config) with `shaping` appended as the
// body of the shaping: section ("" = the default schedules) and `memory` as extra memory keys.
std::string MiraConfig(const std::string& shaping, const std::string& memory = "") {
  std::string c = Common("mira") + "memory:\n  init: prior.json\n" + memory;
  if (!shaping.empty()) c += "shaping:\n" + shaping;
  return c;
}

const char* kNoShaping =
    "  xi:\n"
    "    kind: constant\n"
    "    start: 0.0\n"
    "  eta:\n"
    "    kind: constant\n"
    "    start: 1.0\n";

// The oracle prior for the config's training levels, from the key pickup on, as prior.json.
void WriteOraclePrior(const TempDir& dir, const std::string& config) {
  const auto r =
      RunMira({"graph", "oracle", config, "--from-stage", "2", "-o", "prior.json"}, dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  REQUIRE(fs::is_regular_file(dir / "prior.json"));
}

size_t SegmentCount(const fs::path& graph_file) {
  return json::parse(ReadText(graph_file))["segments"].size();
}

// The cells of `run` under the columns of `reference`, less the wall-clock ones, header first.
std::vector<std::vector<std::string>> ColumnsOf(const Csv& run, const Csv& reference) {
  std::vector<size_t> keep;
  std::vector<std::string> names;
  for (const std::string& name : reference.header) {
    if (name == "time/time_elapsed" || name == "time/fps") continue;
    keep.push_back(run.Index(name));
    names.push_back(name);
  }
  std::vector<std::vector<std::string>> out = {names};
  for (const auto& r : run.rows) {
    std::vector<std::string> cells;
    for (size_t i : keep) cells.push_back(r.at(i));
    out.push_back(cells);
  }
  return out;
}

// The graph snapshots of a run folder, file name -> content.
std::map<std::string, std::string> Snapshots(const fs::path& run) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::directory_iterator(run / "memory")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("graph_", 0) == 0 && e.path().extension() == ".json") {
      out[name] = ReadText(e.path());
    }
  }
  return out;
}

const std::vector<std::string> kMiraColumns = {"shaping/xi",
                                               "shaping/eta",
                                               "shaping/xi_over_eta",
                                               "shaping/u_mean",
                                               "shaping/u_nonzero_frac",
                                               "shaping/adv_abs_mean",
                                               "memory/nodes",
                                               "memory/segments",
                                               "memory/added",
                                               "memory/replaced",
                                               "memory/validated",
                                               "memory/pruned",
                                               "llm/queries_offline",
                                               "llm/queries_online",
                                               "llm/completions",
                                               "llm/cache_hits",
                                               "llm/screened_out",
                                               "llm/errors",
                                               "llm/grafts",
                                               "llm/injections_active",
                                               "llm/tokens_in",
                                               "llm/tokens_out"};

}  // namespace

TEST_CASE("MIRA with xi 0 and eta 1 writes the PPO run's rows and computes utility aside",
          "[methods][mira]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", PpoConfig());
  WriteText(dir / "mira.yaml", MiraConfig(kNoShaping));
  WriteOraclePrior(dir, "ppo.yaml");
  REQUIRE(RunMira({"train", "ppo.yaml", "--run-dir", "ppo"}, dir.path()).exit_code == 0);
  const auto m = RunMira({"train", "mira.yaml", "--run-dir", "mira"}, dir.path());
  INFO(m.err);
  REQUIRE(m.exit_code == 0);

  const Csv ppo = ReadCsv(dir / "ppo/progress.csv");
  const Csv mira = ReadCsv(dir / "mira/progress.csv");
  REQUIRE(ppo.rows.size() == 8);
  REQUIRE(mira.rows.size() == 8);
  // Every PPO column is there, in PPO's order, followed by MIRA's own.
  REQUIRE(mira.header.size() == ppo.header.size() + kMiraColumns.size());
  CHECK(std::equal(ppo.header.begin(), ppo.header.end(), mira.header.begin()));
  CHECK(std::equal(kMiraColumns.begin(), kMiraColumns.end(),
                   mira.header.begin() + static_cast<long>(ppo.header.size())));
  CHECK(ColumnsOf(mira, ppo) == ColumnsOf(ppo, ppo));
  CHECK(ReadText(dir / "mira/episodes.csv") == ReadText(dir / "ppo/episodes.csv"));
  // Also with the shaping step before advantage normalisation: 1·A + 0·U is A either way.
  REQUIRE(RunMira({"train", "mira.yaml", "--run-dir", "before", "--set",
                   "shaping.order=before_normalisation"},
                  dir.path())
              .exit_code == 0);
  CHECK(ColumnsOf(ReadCsv(dir / "before/progress.csv"), ppo) == ColumnsOf(ppo, ppo));

  // The weights are the constants, and the prior did produce utility: it just had no weight.
  for (double xi : mira.Numbers("shaping/xi")) CHECK(xi == 0.0);
  for (double eta : mira.Numbers("shaping/eta")) CHECK(eta == 1.0);
  for (double d : mira.Numbers("shaping/xi_over_eta")) CHECK(d == 0.0);
  const auto u = mira.Numbers("shaping/u_mean");
  CHECK(*std::max_element(u.begin(), u.end()) > 0.0);
  for (const auto& row : mira.rows) {
    for (const std::string& c : kMiraColumns) {
      INFO(c);
      CHECK_FALSE(row.at(mira.Index(c)).empty());
    }
  }
  // The graph starts as the prior and changes only by what the memory/* columns count.
  const auto segments = mira.Numbers("memory/segments");
  const auto added = mira.Numbers("memory/added");
  const auto pruned = mira.Numbers("memory/pruned");
  double expected = static_cast<double>(SegmentCount(dir / "prior.json"));
  REQUIRE(expected > 0);
  for (size_t i = 0; i < segments.size(); ++i) {
    expected += added[i] - pruned[i];
    INFO("iteration " << i + 1);
    CHECK(segments[i] == expected);
  }
}

TEST_CASE("MIRA with xi above 0 shapes the advantages and keeps xi within delta times eta",
          "[methods][mira]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", PpoConfig());
  WriteText(dir / "mira.yaml", MiraConfig(""));  // the default linear schedules
  WriteOraclePrior(dir, "ppo.yaml");
  REQUIRE(RunMira({"train", "ppo.yaml", "--run-dir", "ppo"}, dir.path()).exit_code == 0);
  const auto m = RunMira({"train", "mira.yaml", "--run-dir", "mira"}, dir.path());
  INFO(m.err);
  REQUIRE(m.exit_code == 0);

  const Csv ppo = ReadCsv(dir / "ppo/progress.csv");
  const Csv mira = ReadCsv(dir / "mira/progress.csv");
  REQUIRE(mira.rows.size() == 8);
  CHECK(ColumnsOf(mira, ppo) != ColumnsOf(ppo, ppo));
  // The first batch is collected by the same initial policy; its update already differs.
  const auto first = ColumnsOf(mira, ppo)[1], first_ppo = ColumnsOf(ppo, ppo)[1];
  CHECK(first[0] == first_ppo[0]);  // time/total_timesteps
  CHECK(first != first_ppo);

  const auto xi = mira.Numbers("shaping/xi");
  const auto eta = mira.Numbers("shaping/eta");
  const auto ratio = mira.Numbers("shaping/xi_over_eta");
  const auto u = mira.Numbers("shaping/u_mean");
  const auto nonzero = mira.Numbers("shaping/u_nonzero_frac");
  CHECK(*std::max_element(u.begin(), u.end()) > 0.0);
  for (size_t i = 0; i < xi.size(); ++i) {
    INFO("iteration " << i + 1 << ": xi " << xi[i] << ", eta " << eta[i]);
    CHECK(xi[i] >= 0.0);
    CHECK(eta[i] > 0.0);
    CHECK(eta[i] <= 1.0);
    CHECK(xi[i] <= 0.9 * eta[i] + 1e-12);
    CHECK(ratio[i] == Approx(xi[i] / eta[i]).margin(1e-12));
    CHECK(ratio[i] <= 0.9 + 1e-12);
    CHECK(nonzero[i] >= 0.0);
    CHECK(nonzero[i] <= 1.0);
  }
  // Defaults: xi 0.25 -> 0 and eta 0.5 -> 1 over the first 40% of the frames; the weights of
  // iteration k are taken at progress (k - 1) / 8.
  CHECK(xi[0] == Approx(0.25));
  CHECK(eta[0] == Approx(0.5));
  CHECK(xi[1] == Approx(0.25 * (1 - 0.125 / 0.4)));
  CHECK(eta[1] == Approx(0.5 + 0.5 * 0.125 / 0.4));
  CHECK(xi[1] < xi[0]);
  for (size_t i = 4; i < xi.size(); ++i) {
    CHECK(xi[i] == 0.0);
    CHECK(eta[i] == 1.0);
  }
}

TEST_CASE("two identical MIRA runs write identical rows and graph snapshots", "[methods][mira]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", PpoConfig());
  WriteText(dir / "mira.yaml", MiraConfig("", "  snapshot_every: 0\n"));
  WriteOraclePrior(dir, "ppo.yaml");
  REQUIRE(RunMira({"train", "mira.yaml", "--run-dir", "a"}, dir.path()).exit_code == 0);
  REQUIRE(RunMira({"train", "mira.yaml", "--run-dir", "b"}, dir.path()).exit_code == 0);
  CHECK(ProgressWithoutTimes(dir / "a/progress.csv") ==
        ProgressWithoutTimes(dir / "b/progress.csv"));
  CHECK(ReadText(dir / "a/episodes.csv") == ReadText(dir / "b/episodes.csv"));
  // snapshot_every 0: one snapshot, at the end.
  const auto a = Snapshots(dir / "a");
  REQUIRE(a.size() == 1);
  CHECK(a.begin()->first == "graph_000008.json");
  CHECK(Snapshots(dir / "b") == a);
  const json final_graph = json::parse(a.begin()->second);
  CHECK(final_graph["iteration"] == 8);
  CHECK(final_graph["total_timesteps"] == 4096);
  CHECK(final_graph["env"] == "doorkey");
}

TEST_CASE("a MIRA run killed with SIGKILL and resumed matches an uninterrupted one",
          "[methods][mira]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", PpoConfig());
  // 60 iterations, checkpoints every 3, snapshots every 2: the resumed run has to write again
  // the snapshots taken after its last checkpoint. A short prune window and every completed
  // phase offered keep the graph changing (segments added, replaced, validated and pruned).
  WriteText(dir / "mira.yaml", MiraConfig("",
                                          "  snapshot_every: 2\n"
                                          "  prune_window: 3\n"
                                          "  agent_segments: completed\n"
                                          "  agent_min_r_hat: 0.0\n"));
  WriteOraclePrior(dir, "ppo.yaml");
  const std::vector<std::string> sets = {"--set", "train.total_frames=30720", "--set",
                                         "train.checkpoint_every=3"};
  std::vector<std::string> whole = {"train", "mira.yaml", "--run-dir", "whole"};
  whole.insert(whole.end(), sets.begin(), sets.end());
  REQUIRE(RunMira(whole, dir.path()).exit_code == 0);

  // Kill once a few iterations are logged (header + 7 rows: past the checkpoint at 6).
  std::vector<std::string> killed = {"train", "mira.yaml", "--run-dir", "killed"};
  killed.insert(killed.end(), sets.begin(), sets.end());
  REQUIRE(RunMiraAndKill(killed, dir.path(), "killed/progress.csv", 8));
  REQUIRE_FALSE(fs::exists(dir / "killed/summary.json"));
  const size_t rows_at_kill = Lines(ReadText(dir / "killed/progress.csv")).size();
  REQUIRE(rows_at_kill >= 8);
  REQUIRE(rows_at_kill < 61);

  // The graph keeps changing after the kill, so the resumed run needs the graph it saved.
  const Csv whole_progress = ReadCsv(dir / "whole/progress.csv");
  double changes_after_kill = 0;
  for (const char* c : {"memory/added", "memory/replaced", "memory/pruned"}) {
    const auto v = whole_progress.Numbers(c);
    for (size_t i = rows_at_kill - 1; i < v.size(); ++i) changes_after_kill += v[i];
  }
  CHECK(changes_after_kill > 0);

  std::vector<std::string> resume = {"train", "mira.yaml", "--run-dir", "killed", "--resume"};
  resume.insert(resume.end(), sets.begin(), sets.end());
  const auto resumed = RunMira(resume, dir.path());
  INFO(resumed.err);
  REQUIRE(resumed.exit_code == 0);
  CHECK_THAT(resumed.err, Catch::Contains("resumed from"));
  CHECK(ProgressWithoutTimes(dir / "killed/progress.csv") ==
        ProgressWithoutTimes(dir / "whole/progress.csv"));
  CHECK(ReadText(dir / "killed/episodes.csv") == ReadText(dir / "whole/episodes.csv"));
  const auto whole_snapshots = Snapshots(dir / "whole");
  const auto killed_snapshots = Snapshots(dir / "killed");
  REQUIRE(whole_snapshots.size() == 30);
  REQUIRE(whole_snapshots.rbegin()->first == "graph_000060.json");
  REQUIRE(killed_snapshots.count("graph_000060.json") == 1);
  CHECK(killed_snapshots.at("graph_000060.json") == whole_snapshots.at("graph_000060.json"));
  CHECK(killed_snapshots == whole_snapshots);
  CHECK(json::parse(ReadText(dir / "killed/meta.json"))["status"] == "done");
}

TEST_CASE("MIRA snapshots its graph every snapshot_every iterations and graph stats reads them",
          "[methods][mira]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", PpoConfig());
  WriteText(dir / "mira.yaml", MiraConfig("", "  snapshot_every: 3\n"));
  WriteOraclePrior(dir, "ppo.yaml");
  REQUIRE(RunMira({"train", "mira.yaml", "--run-dir", "run"}, dir.path()).exit_code == 0);
  const auto snapshots = Snapshots(dir / "run");
  std::vector<std::string> names;
  for (const auto& [name, text] : snapshots) names.push_back(name);
  CHECK(names ==
        std::vector<std::string>{"graph_000003.json", "graph_000006.json", "graph_000008.json"});

  const auto r = RunMira({"graph", "stats", "run"}, dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto lines = Lines(r.out);
  REQUIRE(lines.size() == 4);
  CHECK(lines[0] ==
        "iteration,total_timesteps,episode_clock,goals,segments,offline_llm,online_llm,agent,"
        "levels,mean_confidence,mean_r_hat,offline_llm_used,online_llm_used,agent_used");
  const Csv progress = ReadCsv(dir / "run/progress.csv");
  const auto episodes = progress.Numbers("time/episodes");
  const auto nodes = progress.Numbers("memory/nodes");
  const auto segments = progress.Numbers("memory/segments");
  const int64_t iterations[] = {3, 6, 8};
  for (size_t k = 0; k < 3; ++k) {
    const auto cells = mira::core::ParseCsvLine(lines[k + 1]);
    REQUIRE(cells.size() == 14);
    const int64_t it = iterations[k];
    INFO("snapshot at iteration " << it);
    CHECK(std::stoll(cells[0]) == it);
    CHECK(std::stoll(cells[1]) == it * 512);
    // The snapshot is the graph after its iteration: the progress row of that iteration.
    CHECK(std::stod(cells[2]) == episodes[it - 1]);
    CHECK(std::stod(cells[4]) == segments[it - 1]);
    CHECK(std::stod(cells[3]) + std::stod(cells[4]) == nodes[it - 1]);
    CHECK(std::stoll(cells[5]) + std::stoll(cells[6]) + std::stoll(cells[7]) ==
          std::stoll(cells[4]));
    CHECK(std::stoll(cells[8]) <= 8);  // levels: the training levels
    const json g = json::parse(snapshots.at(names[k]));
    CHECK(g["iteration"] == it);
    CHECK(g["segments"].size() == static_cast<size_t>(std::stoll(cells[4])));
    // Used: the segments of each source that have contributed utility.
    int64_t used[3] = {0, 0, 0};
    const std::vector<std::string> sources = {"offline_llm", "online_llm", "agent"};
    for (const json& seg : g["segments"]) {
      const auto at = std::find(sources.begin(), sources.end(), seg["source"].get<std::string>());
      REQUIRE(at != sources.end());
      if (seg["accesses"].get<int64_t>() > 0) ++used[at - sources.begin()];
    }
    for (int i = 0; i < 3; ++i) CHECK(std::stoll(cells[11 + i]) == used[i]);
    for (int i = 0; i < 3; ++i) CHECK(std::stoll(cells[11 + i]) <= std::stoll(cells[5 + i]));
    if (k == 2) CHECK(used[0] > 0);  // the oracle prior's segments guided the agent
  }
  // -o writes the same CSV to a file.
  REQUIRE(RunMira({"graph", "stats", "run", "-o", "stats.csv"}, dir.path()).exit_code == 0);
  CHECK(ReadText(dir / "stats.csv") == r.out);
}

TEST_CASE("mira config resolves only the schedule fields a kind reads", "[methods][mira]") {
  TempDir dir;
  WriteText(dir / "mira.yaml", MiraConfig("  xi:\n"
                                          "    kind: step\n"
                                          "    values: [0.25, 0.15]\n"
                                          "    boundaries: [0.5]\n"
                                          "  eta:\n"
                                          "    kind: exponential\n"
                                          "    start: 0.5\n"
                                          "    end: 1.0\n"
                                          "    half_life: 0.2\n"));
  const auto r = RunMira({"config", (dir / "mira.yaml").string()});
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("  xi:\n    kind: step\n") &&
                        Catch::Contains("    boundaries: [0.5]\n") &&
                        Catch::Contains("    half_life: 0.2\n") &&
                        Catch::Contains("  delta: 0.9\n") && Catch::Contains("  init: prior.json"));
  // A step schedule reads no start; an exponential one no end_at.
  CHECK_THAT(r.out, !Catch::Contains("end_at") && !Catch::Contains("success_target"));
  // A PPO config resolves without the MIRA sections.
  WriteText(dir / "ppo.yaml", PpoConfig());
  const auto p = RunMira({"config", (dir / "ppo.yaml").string()});
  REQUIRE(p.exit_code == 0);
  CHECK_THAT(p.out, !Catch::Contains("shaping") && !Catch::Contains("memory:"));
}

TEST_CASE("bad shaping settings exit 2 naming the key", "[methods][mira]") {
  TempDir dir;
  const auto config_error = [&](const std::string& name, const std::string& text) {
    WriteText(dir / name, text);
    const auto r = RunMira({"config", (dir / name).string()});
    INFO(name << ": " << r.err);
    CHECK(r.exit_code == 2);
    CHECK(r.out.empty());
    CHECK_THAT(r.err, Catch::Contains((dir / name).string()));
    return r.err;
  };
  // xi 0.6 > delta * eta = 0.9 * 0.5 at the start.
  const std::string over = config_error("over.yaml", MiraConfig("  delta: 0.9\n"
                                                                "  xi:\n"
                                                                "    start: 0.6\n"
                                                                "  eta:\n"
                                                                "    start: 0.5\n"));
  CHECK_THAT(over, Catch::Contains("key 'shaping.xi") &&
                       Catch::Contains("xi <= delta * eta fails at progress 0.000") &&
                       Catch::Contains("xi = 0.6, eta = 0.5, delta = 0.9"));
  // The same bound exactly met is accepted.
  WriteText(dir / "edge.yaml", MiraConfig("  delta: 0.9\n"
                                          "  xi:\n"
                                          "    start: 0.45\n"
                                          "  eta:\n"
                                          "    start: 0.5\n"));
  CHECK(RunMira({"config", (dir / "edge.yaml").string()}).exit_code == 0);
  // A constraint broken late in the run: xi constant 0.5 with eta falling from 1 to 0.5.
  const std::string late = config_error("late.yaml", MiraConfig("  xi:\n"
                                                                "    kind: constant\n"
                                                                "    start: 0.5\n"
                                                                "  eta:\n"
                                                                "    kind: linear\n"
                                                                "    start: 1.0\n"
                                                                "    end: 0.5\n"
                                                                "    end_at: 1.0\n"));
  CHECK_THAT(late, Catch::Contains("key 'shaping.xi") && Catch::Contains("xi <= delta * eta"));
  // delta must stay below 1.
  const std::string delta = config_error("delta.yaml", MiraConfig("  delta: 1.0\n"));
  CHECK_THAT(delta, Catch::Contains("'shaping.delta'"));
  // A step schedule needs one value more than boundaries.
  const std::string step = config_error("step.yaml", MiraConfig("  xi:\n"
                                                                "    kind: step\n"
                                                                "    values: [0.25, 0.15]\n"
                                                                "    boundaries: [0.2, 0.5]\n"));
  CHECK_THAT(step, Catch::Contains("key 'shaping.xi.values'") &&
                       Catch::Contains("(2 boundaries, 2 values)"));
  const std::string order = config_error("order.yaml", MiraConfig("  xi:\n"
                                                                  "    kind: step\n"
                                                                  "    values: [0.25, 0.15, 0.1]\n"
                                                                  "    boundaries: [0.5, 0.2]\n"));
  CHECK_THAT(order, Catch::Contains("key 'shaping.xi.boundaries'") && Catch::Contains("ascending"));
  // A field the kind does not read.
  const std::string unused = config_error("unused.yaml", MiraConfig("  xi:\n"
                                                                    "    kind: linear\n"
                                                                    "    half_life: 0.2\n"));
  CHECK_THAT(unused, Catch::Contains("key 'shaping.xi.half_life': is not used by a 'linear' "
                                     "schedule"));
  // A base config's field for another kind is left out when a layer above changes the kind.
  WriteText(dir / "base.yaml", MiraConfig("  xi:\n    kind: exponential\n    half_life: 0.2\n"));
  WriteText(dir / "child.yaml", "extends: base.yaml\nshaping:\n  xi:\n    kind: linear\n");
  const auto child = RunMira({"config", (dir / "child.yaml").string()});
  INFO(child.err);
  CHECK(child.exit_code == 0);
  CHECK_THAT(child.out,
             Catch::Contains("    kind: linear\n") && !Catch::Contains("    half_life:"));
  const std::string eta_unused = config_error("eta_unused.yaml", MiraConfig("  eta:\n"
                                                                            "    kind: constant\n"
                                                                            "    start: 1.0\n"
                                                                            "    end: 0.5\n"));
  CHECK_THAT(eta_unused, Catch::Contains("key 'shaping.eta.end': is not used by a 'constant'"));
  // An unknown kind.
  const std::string kind = config_error("kind.yaml", MiraConfig("  xi:\n    kind: sawtooth\n"));
  CHECK_THAT(kind, Catch::Contains("shaping.xi.kind"));
}

TEST_CASE("an xi above delta times eta is reported at the line that sets it", "[methods][mira]") {
  TempDir dir;
  const std::string text = MiraConfig(
      "  delta: 0.9\n"
      "  xi:\n"
      "    start: 0.6\n"
      "  eta:\n"
      "    start: 0.5\n");
  WriteText(dir / "over.yaml", text);
  const auto r = RunMira({"config", (dir / "over.yaml").string()});
  CHECK(r.exit_code == 2);
  // file:line: of shaping.xi.start or shaping.eta.start, the values that break the bound, as
  // every other config error gives (not "(default of shaping.xi.kind)", a key the file never set).
  const auto line_of = [&](const std::string& line) {
    const auto lines = Lines(text);
    return std::to_string(std::find(lines.begin(), lines.end(), line) - lines.begin() + 1);
  };
  const std::string file = (dir / "over.yaml").string();
  CHECK_THAT(
      r.err,
      Catch::Contains(file + ":" + line_of("    start: 0.6") + ":5: key 'shaping.xi.start'") ||
          Catch::Contains(file + ":" + line_of("    start: 0.5") + ":5: key 'shaping.eta.start'"));
}

TEST_CASE("a schedule field the default kind does not read is refused", "[methods][mira]") {
  TempDir dir;
  // No kind given: xi is linear, which has no half_life. Silently dropping the value would run
  // another schedule than the one the file describes.
  WriteText(dir / "mira.yaml", MiraConfig("  xi:\n    half_life: 0.2\n"));
  const auto r = RunMira({"config", (dir / "mira.yaml").string()});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Contains((dir / "mira.yaml").string()) &&
                        Catch::Contains("key 'shaping.xi.half_life': is not used by a 'linear' "
                                        "schedule"));
}

TEST_CASE("more offline questions than training levels is said, not clamped without a word",
          "[methods][mira]") {
  const auto r = RunMira({"config", (mira::test::SourceDir() / "configs" / "doorkey.yaml").string(),
                          "--set", "llm.offline_queries=100"});
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.err, Catch::Contains("llm.offline_queries 100 is more than the 64 training "
                                    "level(s); one question per level, 64 in all"));
  const auto fits =
      RunMira({"config", (mira::test::SourceDir() / "configs" / "doorkey.yaml").string(), "--set",
               "llm.offline_queries=64"});
  CHECK_THAT(fits.err, !Catch::Contains("offline_queries"));
}

TEST_CASE("MIRA sections under another method are ignored with a warning naming the keys",
          "[methods][mira]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml",
            PpoConfig() + "memory:\n  prune_window: 50\nshaping:\n  delta: 0.5\n");
  const auto r = RunMira({"config", (dir / "ppo.yaml").string()});
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.err, Catch::Contains("method 'ppo' does not use memory.prune_window, "
                                    "shaping.delta (ignored)"));
  CHECK_THAT(r.out, !Catch::Contains("memory:") && !Catch::Contains("shaping:"));
  // So a MIRA config with --set method=ppo is the PPO config.
  WriteText(dir / "plain.yaml", PpoConfig());
  WriteText(dir / "mira.yaml", MiraConfig(""));
  const auto as_ppo = RunMira({"config", (dir / "mira.yaml").string(), "--set", "method=ppo"});
  REQUIRE(as_ppo.exit_code == 0);
  CHECK_THAT(as_ppo.err, Catch::Contains("does not use memory.init (ignored)"));
  // A MIRA config of the paper's kind sets many MIRA keys: one short line by section.
  const auto doorkey =
      RunMira({"config", (mira::test::SourceDir() / "configs" / "doorkey.yaml").string(), "--set",
               "method=ppo"});
  REQUIRE(doorkey.exit_code == 0);
  const auto warnings = Lines(doorkey.err);
  INFO(doorkey.err);
  CHECK(std::count_if(warnings.begin(), warnings.end(), [](const std::string& l) {
          return l.find("does not use") != std::string::npos;
        }) == 1);
  CHECK_THAT(doorkey.err, Catch::Contains("shaping.* (") && Catch::Contains("llm.* (") &&
                              Catch::Contains(" keys)"));
  for (const std::string& l : warnings) CHECK(l.size() < 200);
  CHECK(as_ppo.out == RunMira({"config", (dir / "plain.yaml").string()}).out);
  // The MIRA-only prior choices still exclude each other.
  const auto both =
      RunMira({"config", (dir / "mira.yaml").string(), "--set", "memory.oracle_from_stage=2"});
  CHECK(both.exit_code == 2);
  CHECK_THAT(both.err, Catch::Contains("key 'memory.oracle_from_stage'"));
}

TEST_CASE("memory.oracle_from_stage trains like memory.init with the graph oracle file",
          "[methods][mira]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", PpoConfig());
  WriteOraclePrior(dir, "ppo.yaml");
  WriteText(dir / "file.yaml", MiraConfig("", "  snapshot_every: 0\n"));
  std::string oracle = MiraConfig("", "  snapshot_every: 0\n");
  oracle.replace(oracle.find("  init: prior.json\n"), 19, "  oracle_from_stage: 2\n");
  WriteText(dir / "oracle.yaml", oracle);
  REQUIRE(RunMira({"train", "file.yaml", "--run-dir", "file"}, dir.path()).exit_code == 0);
  const auto r = RunMira({"train", "oracle.yaml", "--run-dir", "oracle"}, dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(ProgressWithoutTimes(dir / "oracle/progress.csv") ==
        ProgressWithoutTimes(dir / "file/progress.csv"));
  CHECK(Snapshots(dir / "oracle") == Snapshots(dir / "file"));
}

TEST_CASE("memory.init refuses a graph of another env or a corrupt file, naming the file",
          "[methods][mira]") {
  TempDir dir;
  // A prior written for LavaCrossing, given to a DoorKey run.
  WriteText(dir / "lava.yaml",
            "method: ppo\nenv:\n  name: lavacrossing\n  train_levels: {count: 2, start: 0}\n");
  REQUIRE(RunMira({"graph", "oracle", "lava.yaml", "-o", "lava.json"}, dir.path()).exit_code == 0);
  WriteText(dir / "mira.yaml", MiraConfig(""));
  const auto other = RunMira(
      {"train", "mira.yaml", "--run-dir", "other", "--set", "memory.init=lava.json"}, dir.path());
  CHECK(other.exit_code == 2);
  CHECK_THAT(other.err, Catch::Contains("lava.json") && Catch::Contains("lavacrossing") &&
                            Catch::Contains("memory.init"));
  CHECK_FALSE(fs::exists(dir / "other/summary.json"));

  // Not JSON at all.
  WriteText(dir / "prior.json", "{\"format\": \"mira-graph\", \"version\": 1, \"env\": ");
  const auto corrupt = RunMira({"train", "mira.yaml", "--run-dir", "corrupt"}, dir.path());
  INFO(corrupt.err);
  CHECK((corrupt.exit_code == 1 || corrupt.exit_code == 2));
  CHECK_THAT(corrupt.err, Catch::Contains("prior.json") && Catch::Contains("not valid JSON"));

  // Missing.
  fs::remove(dir / "prior.json");
  const auto missing = RunMira({"train", "mira.yaml", "--run-dir", "missing"}, dir.path());
  CHECK((missing.exit_code == 1 || missing.exit_code == 2));
  CHECK_THAT(missing.err, Catch::Contains("prior.json"));

  // Valid JSON whose segment does not follow its level: named down to the step.
  WriteText(dir / "ppo.yaml", PpoConfig());
  WriteOraclePrior(dir, "ppo.yaml");
  json prior = json::parse(ReadText(dir / "prior.json"));
  json* segment = nullptr;
  for (json& s : prior["segments"]) {
    if (s["steps"].size() >= 2) {
      segment = &s;
      break;
    }
  }
  REQUIRE(segment != nullptr);
  auto& steps = (*segment)["steps"];
  const uint64_t first_id = (*segment)["id"].get<uint64_t>();
  steps[1][0] = steps[1][0].get<int>() == 1 ? 2 : 1;  // move the second step's x
  WriteText(dir / "prior.json", prior.dump());
  const auto bad = RunMira({"train", "mira.yaml", "--run-dir", "bad"}, dir.path());
  CHECK(bad.exit_code == 1);
  CHECK_THAT(bad.err, Catch::Contains("prior.json: segment " + std::to_string(first_id) +
                                      ", step 2: the actions lead to"));
}

TEST_CASE("memory.init is read relative to the config file that sets it", "[methods][mira]") {
  TempDir dir;
  WriteText(dir / "cfg/ppo.yaml", PpoConfig());
  REQUIRE(RunMira({"graph", "oracle", "cfg/ppo.yaml", "--from-stage", "2", "-o", "cfg/prior.json"},
                  dir.path())
              .exit_code == 0);
  WriteText(dir / "cfg/mira.yaml", MiraConfig(""));
  // Run from the parent folder: prior.json is found beside cfg/mira.yaml, not in the working one.
  const auto r =
      RunMira({"train", "cfg/mira.yaml", "--run-dir", "run", "--set", "train.total_frames=512"},
              dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.err, Catch::Contains("memory graph from cfg/prior.json: "));
  const Csv progress = ReadCsv(dir / "run/progress.csv");
  REQUIRE(progress.rows.size() == 1);
  const double prior = static_cast<double>(SegmentCount(dir / "cfg/prior.json"));
  REQUIRE(prior > 0);
  CHECK(progress.Numbers("memory/segments")[0] ==
        prior + progress.Numbers("memory/added")[0] - progress.Numbers("memory/pruned")[0]);
}

namespace {

// MIRA with an empty graph (U is 0 everywhere, so every episode counts for the online trigger)
// and online guidance from the simulated teacher: the per-episode trigger and the all-envs
// injection (the earlier behaviour), or the defaults (per-stage trigger, situation injection).
std::string OnlineConfig(int budget, bool defaults = false) {
  return Common("mira") +
         "llm:\n"
         "  cache_dir: cache\n" +
         (defaults ? std::string("")
                   : std::string("  online_trigger_scope: episode\n"
                                 "  injection_scope: all_envs\n"
                                 "  injection_steps: 10\n")) +
         "  online_trigger: 2\n"
         "  online_cooldown: 3\n"
         "  online_budget: " +
         std::to_string(budget) +
         "\n"
         // xi stays above llm.online_min_xi for the whole (short) run.
         "shaping:\n"
         "  xi: {end_at: 1.0}\n";
}

}  // namespace

TEST_CASE("MIRA asks online after zero-utility episodes and never beyond its budget",
          "[methods][mira][online]") {
  TempDir dir;
  WriteText(dir / "online.yaml", OnlineConfig(3));
  const auto r = RunMira({"train", "online.yaml", "--run-dir", "run"}, dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const Csv p = ReadCsv(dir / "run/progress.csv");
  const std::vector<double> online = p.Numbers("llm/queries_online");
  // Counts only grow, stop at the budget, and the budget is used (episodes end often here).
  CHECK(std::is_sorted(online.begin(), online.end()));
  CHECK(online.back() == 3);
  for (double v : p.Numbers("llm/queries_offline")) CHECK(v == 0);
  // Every online question is in the call log, with its answer and screening result.
  int logged = 0;
  for (const std::string& line : Lines(ReadText(dir / "run/llm/calls.jsonl"))) {
    const json entry = json::parse(line);
    if (entry["kind"] == "online") {
      ++logged;
      CHECK(entry.contains("result"));
      CHECK(entry.contains("answer"));
    }
  }
  CHECK(logged == 3);
  // The teacher sees nothing to act on in most views and discourages object actions: those
  // answers bias the behaviour policy for a few steps (counted), grafts add segments.
  const std::vector<double> biased = p.Numbers("llm/injections_active");
  const std::vector<double> grafts = p.Numbers("llm/grafts");
  CHECK(std::accumulate(biased.begin(), biased.end(), 0.0) + grafts.back() > 0);
  for (double b : biased) CHECK(b <= 8 * 10);  // 8 envs, at most 10 steps each per answer
}

TEST_CASE("MIRA's per-stage trigger asks about the stage where episodes get stuck, within budget",
          "[methods][mira][online]") {
  TempDir dir;
  WriteText(dir / "online.yaml", OnlineConfig(4, /*defaults=*/true));
  const auto r =
      RunMira({"train", "online.yaml", "--run-dir", "run", "--set", "train.total_frames=16384"},
              dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const Csv p = ReadCsv(dir / "run/progress.csv");
  const std::vector<double> online = p.Numbers("llm/queries_online");
  CHECK(std::is_sorted(online.begin(), online.end()));
  CHECK(online.back() >= 1);
  CHECK(online.back() <= 4);
  int logged = 0;
  for (const std::string& line : Lines(ReadText(dir / "run/llm/calls.jsonl"))) {
    if (json::parse(line)["kind"] == "online") ++logged;
  }
  CHECK(logged == static_cast<int>(online.back()));
  // Every online graft is a target-frame node of its own.
  const auto snapshots = Snapshots(dir / "run");
  REQUIRE(!snapshots.empty());
  const json graph = json::parse(snapshots.rbegin()->second);
  for (const json& s : graph["segments"]) {
    if (s["source"] == "online_llm") CHECK(s["frame"] == "target");
  }
}

TEST_CASE("MIRA's late teacher switch sends later online questions to the other teacher",
          "[methods][mira][online]") {
  TempDir dir;
  WriteText(dir / "online.yaml", OnlineConfig(12));
  const auto r = RunMira({"train", "online.yaml", "--run-dir", "run", "--set",
                          "train.total_frames=30720", "--set", "llm.switch_at=0.1"},
                         dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  // Progress at each question, from the iteration that asked it: the log lines are in order, so
  // the first teacher's questions all come before the switched one's.
  int before = 0, after = 0;
  bool switched = false;
  for (const std::string& line : Lines(ReadText(dir / "run/llm/calls.jsonl"))) {
    const json entry = json::parse(line);
    if (entry["kind"] != "online") continue;
    const std::string provider = entry["provider"];
    const bool late = provider.find("simulated:unreliable") == 0;
    if (late) switched = true;
    CHECK(late == switched);  // never back to the first teacher
    ++(late ? after : before);
  }
  CHECK(before > 0);
  CHECK(after > 0);
  // One budget for both teachers, and the columns count both.
  const Csv p = ReadCsv(dir / "run/progress.csv");
  CHECK(p.Numbers("llm/queries_online").back() == before + after);
  CHECK(before + after <= 12);

  // llm.switch_confident false: the late teacher's wrong parts come with low token
  // probabilities, so screening catches answers it let through when they were confident.
  const auto screened_late = [&](const std::string& confident) {
    const std::string run = "run_" + confident;
    const auto q =
        RunMira({"train", "online.yaml", "--run-dir", run, "--set", "train.total_frames=30720",
                 "--set", "llm.switch_at=0.1", "--set", "llm.switch_screening=true", "--set",
                 "llm.switch_confident=" + confident},
                dir.path());
    INFO(q.err);
    REQUIRE(q.exit_code == 0);
    int late = 0, out = 0;
    for (const std::string& line : Lines(ReadText(dir / run / "llm/calls.jsonl"))) {
      const json entry = json::parse(line);
      if (std::string(entry["provider"]).find("simulated:unreliable") != 0) continue;
      ++late;
      out += entry["result"] == "screened_out";
    }
    REQUIRE(late > 0);
    return std::pair{late, out};
  };
  const auto [late_confident, out_confident] = screened_late("true");
  const auto [late_unconfident, out_unconfident] = screened_late("false");
  CHECK(out_unconfident > out_confident);
  CHECK(late_unconfident > 0);
  CHECK(late_confident > 0);

  // llm.switch_wrong_action_rate sets the late teacher's error rate alone: at 1 every late
  // answer is wrong (and unsure, so screened out); the first teacher stays accurate.
  const auto all_wrong = RunMira(
      {"train", "online.yaml", "--run-dir", "run_wrong", "--set", "train.total_frames=30720",
       "--set", "llm.switch_at=0.1", "--set", "llm.switch_screening=true", "--set",
       "llm.switch_confident=false", "--set", "llm.switch_wrong_action_rate=1"},
      dir.path());
  INFO(all_wrong.err);
  REQUIRE(all_wrong.exit_code == 0);
  int late_wrong = 0, first = 0;
  for (const std::string& line : Lines(ReadText(dir / "run_wrong/llm/calls.jsonl"))) {
    const json entry = json::parse(line);
    const std::string provider = entry["provider"];
    if (provider.find("simulated:unreliable:w1:") == 0) {
      ++late_wrong;
      CHECK(entry["result"] == "screened_out");
    } else {
      ++first;
      CHECK(provider.find("simulated:accurate_segmented:w0:") == 0);
    }
  }
  CHECK(late_wrong > 0);
  CHECK(first > 0);
}

TEST_CASE("MIRA without an online budget asks nothing online", "[methods][mira][online]") {
  TempDir dir;
  WriteText(dir / "offline.yaml", OnlineConfig(0));
  const auto r = RunMira({"train", "offline.yaml", "--run-dir", "run"}, dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const Csv p = ReadCsv(dir / "run/progress.csv");
  for (double v : p.Numbers("llm/queries_online")) CHECK(v == 0);
  for (double v : p.Numbers("llm/injections_active")) CHECK(v == 0);
  CHECK_FALSE(fs::exists(dir / "cache"));
}

TEST_CASE("MIRA with online guidance resumes after SIGKILL exactly", "[methods][mira][online]") {
  TempDir dir;
  WriteText(dir / "online.yaml", OnlineConfig(12));
  // Also with a late teacher switch, whose questions and counters the checkpoint carries too.
  const std::string late = GENERATE(std::string(), std::string("llm.switch_at=0.1"));
  std::vector<std::string> sets = {"--set", "train.total_frames=30720", "--set",
                                   "train.checkpoint_every=3"};
  if (!late.empty()) sets.insert(sets.end(), {"--set", late});
  std::vector<std::string> whole = {"train", "online.yaml", "--run-dir",
                                    "whole", "--set",       "llm.cache_dir=cache_whole"};
  whole.insert(whole.end(), sets.begin(), sets.end());
  REQUIRE(RunMira(whole, dir.path()).exit_code == 0);
  std::vector<std::string> killed = {"train",  "online.yaml", "--run-dir",
                                     "killed", "--set",       "llm.cache_dir=cache_killed"};
  killed.insert(killed.end(), sets.begin(), sets.end());
  REQUIRE(RunMiraAndKill(killed, dir.path(), "killed/progress.csv", 12));
  REQUIRE_FALSE(fs::exists(dir / "killed/summary.json"));
  // Online questions are asked after the kill point too, so the resumed run needs the trigger,
  // budget and injection state it saved.
  const size_t rows_at_kill = Lines(ReadText(dir / "killed/progress.csv")).size();
  const auto online = ReadCsv(dir / "whole/progress.csv").Numbers("llm/queries_online");
  REQUIRE(rows_at_kill >= 12);
  CHECK(online.back() > online[std::min(online.size(), rows_at_kill) - 1]);
  std::vector<std::string> resume = {"train",
                                     "online.yaml",
                                     "--run-dir",
                                     "killed",
                                     "--resume",
                                     "--set",
                                     "llm.cache_dir=cache_killed"};
  resume.insert(resume.end(), sets.begin(), sets.end());
  const auto resumed = RunMira(resume, dir.path());
  INFO(resumed.err);
  REQUIRE(resumed.exit_code == 0);
  // Everything but the cache's share: questions asked between the checkpoint and the kill are
  // answered from the cache the second time (more hits, fewer provider tokens), which is the
  // cache doing its job.
  const Csv a = ReadCsv(dir / "killed/progress.csv");
  const Csv b = ReadCsv(dir / "whole/progress.csv");
  REQUIRE(a.header == b.header);
  REQUIRE(a.rows.size() == b.rows.size());
  for (size_t c = 0; c < a.header.size(); ++c) {
    const std::string& name = a.header[c];
    if (name == "time/time_elapsed" || name == "time/fps" || name == "llm/cache_hits" ||
        name == "llm/tokens_in" || name == "llm/tokens_out") {
      continue;
    }
    for (size_t r = 0; r < a.rows.size(); ++r) {
      INFO(name << " row " << r);
      CHECK(a.rows[r][c] == b.rows[r][c]);
    }
  }
  CHECK(ReadText(dir / "killed/episodes.csv") == ReadText(dir / "whole/episodes.csv"));
}
