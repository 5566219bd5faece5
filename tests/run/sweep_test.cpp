// Sweep files: expansion into jobs, variant names, errors, shell quoting, and a sweep run end to
// end whose report reads its runs.
#include "mira/run/sweep.h"

#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "mira/core/error.h"
#include "mira/experiment/experiment.h"
#include "support/process.h"

using mira::run::JobCommands;
using mira::run::LoadSweep;
using mira::run::ShellQuote;
using mira::test::TempDir;
using mira::test::WriteText;

namespace {

// A sweep file next to a copy of the tiny DoorKey-5x5 PPO config.
std::filesystem::path WriteSweep(const TempDir& dir, const std::string& body) {
  WriteText(dir / "base.yaml",
            "extends: " + (mira::test::SourceDir() / "configs" / "doorkey5_ppo.yaml").string() +
                "\ntrain:\n  total_frames: 2048\n");
  WriteText(dir / "sweep.yaml", body);
  return dir / "sweep.yaml";
}

bool Contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

}  // namespace

TEST_CASE("a sweep expands variants times grid times seeds, in order", "[run][sweep]") {
  TempDir dir;
  const auto file = WriteSweep(dir, R"(sweep: demo
base: base.yaml
seeds: [3, 5]
set: {ppo.epochs: 2}
variants:
  - {name: a, set: {ppo.learning_rate: 0.001}}
  - {name: b}
grid:
  ppo.entropy_coef: [0.0, 0.01]
  env.num_envs: [4, 8]
)");
  const auto s = LoadSweep(file);
  CHECK(s.name == "demo");
  CHECK(s.runs_root == "runs");
  REQUIRE(s.jobs.size() == 2 * 4 * 2);
  // Variant a first; within it the grid with its first key slowest; seeds innermost.
  CHECK(s.jobs[0].variant == "a_entropy_coef-0.0_num_envs-4");
  CHECK(s.jobs[0].seed == 3);
  CHECK(s.jobs[1].seed == 5);
  CHECK(s.jobs[2].variant == "a_entropy_coef-0.0_num_envs-8");
  CHECK(s.jobs[4].variant == "a_entropy_coef-0.01_num_envs-4");
  CHECK(s.jobs[8].variant == "b_entropy_coef-0.0_num_envs-4");
  const auto& sets = s.jobs[0].sets;
  CHECK(Contains(sets, "ppo.epochs=2"));
  CHECK(Contains(sets, "ppo.learning_rate=0.001"));
  CHECK(Contains(sets, "ppo.entropy_coef=0.0"));
  CHECK(Contains(sets, "env.num_envs=4"));
  CHECK(Contains(sets, "experiment=demo"));
  CHECK(sets.back() == "seed=3");
  CHECK_FALSE(Contains(s.jobs[8].sets, "ppo.learning_rate=0.001"));
  const auto lines = JobCommands(s, "/opt/mira bin/mira");
  REQUIRE(lines.size() == s.jobs.size());
  CHECK(lines[0].rfind("'/opt/mira bin/mira' train ", 0) == 0);
  CHECK(lines[0].find(" --resume --progress none") != std::string::npos);
  CHECK(lines[0].find(" --runs-root runs ") != std::string::npos);
}

TEST_CASE("a --set on the command line wins over the sweep's set, variants and grid",
          "[run][sweep]") {
  TempDir dir;
  const auto file = WriteSweep(dir, R"(sweep: demo
base: base.yaml
seeds: 2
set: {ppo.epochs: 2}
variants:
  - {name: a, set: {ppo.learning_rate: 0.001}}
  - {name: b}
grid:
  ppo.entropy_coef: [0.0, 0.01]
)");
  mira::run::SweepOverrides o;
  o.sets = {"ppo.epochs=3", "ppo.learning_rate=0.002", "ppo.entropy_coef=0.05"};
  const auto s = LoadSweep(file, o);
  REQUIRE(s.jobs.size() == 2 * 2 * 2);
  for (const auto& job : s.jobs) {
    INFO("job " << job.variant << " seed " << job.seed);
    const mira::experiment::Experiment x = mira::experiment::LoadExperiment(s.base, job.sets);
    CHECK(x.config.Int("ppo.epochs") == 3);
    CHECK(x.config.Float("ppo.learning_rate") == 0.002);
    CHECK(x.config.Float("ppo.entropy_coef") == 0.05);
  }
  // The seed belongs to the sweep: --seeds says how many.
  o.sets = {"seed=4"};
  try {
    LoadSweep(file, o);
    FAIL("a --set seed was accepted");
  } catch (const mira::core::ConfigError& e) {
    CHECK_THAT(e.what(), Catch::Contains("--seeds"));
  }
}

TEST_CASE("a sweep without variants or grid is one run per seed", "[run][sweep]") {
  TempDir dir;
  const auto s = LoadSweep(WriteSweep(dir, "base: base.yaml\nseeds: 3\nruns_root: out\n"));
  REQUIRE(s.jobs.size() == 3);
  CHECK(s.name == "sweep");  // the file name
  CHECK(s.jobs[2].seed == 2);
  CHECK(s.jobs[0].variant.empty());
  CHECK(s.runs_root == "out");
}

TEST_CASE("bad sweep files are refused with the file, line and reason", "[run][sweep]") {
  TempDir dir;
  const auto refused = [&](const std::string& body, const std::string& expect) {
    INFO(body);
    try {
      LoadSweep(WriteSweep(dir, body));
      FAIL("accepted");
    } catch (const mira::core::ConfigError& e) {
      const std::string what = e.what();
      INFO(what);
      CHECK(what.find("sweep.yaml") != std::string::npos);
      CHECK(what.find(expect) != std::string::npos);
    }
  };
  refused("base: base.yaml\nseedz: 3\n", "sweep.yaml:2:1: unknown key 'seedz'");
  refused("seeds: 3\n", "no 'base'");
  refused("base: base.yaml\ngrid:\n  seed: [1, 2]\n", "set by the sweep itself");
  refused("base: base.yaml\ngrid:\n  ppo.epochs: []\n", "non-empty list");
  refused("base: base.yaml\nseeds: 0\n", "seeds: a count");
  refused("base: base.yaml\nvariants:\n  - {set: {ppo.epochs: 2}}\n", "each needs a 'name'");
  refused("base: base.yaml\nvariants:\n  - {name: x}\n  - {name: x}\n", "both named 'x'");
  // A config key the schema does not know fails before anything runs, naming the variant.
  refused("base: base.yaml\nvariants:\n  - {name: v1, set: {ppo.epochz: 2}}\n", "variant 'v1'");
  refused("base: base.yaml\ngrid:\n  ppo.epochs: [2, -1]\n", "ppo.epochs");
  refused("base: missing.yaml\n", "missing.yaml");
}

TEST_CASE("every sweep file the repository ships loads, each job's config checked",
          "[run][sweep]") {
  // scripts/reproduce runs these; a misspelt key in one would otherwise surface hours into a
  // study, when its first job of that variant starts.
  const std::filesystem::path dir = mira::test::SourceDir() / "configs" / "paper";
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    INFO(entry.path().filename().string());
    const mira::run::Sweep sweep = LoadSweep(entry.path());
    CHECK(sweep.name == entry.path().stem().string());
    CHECK(sweep.jobs.size() >= 5);
    ++files;
  }
  CHECK(files >= 14);
}

TEST_CASE("shell quoting survives the shell", "[run][sweep]") {
  for (const std::string word :
       {"plain", "with space", "it's", "a\"b", "$HOME", "x;y", "[0.25, 0.15]", "", "*"}) {
    const auto r = mira::test::RunProcess({"/bin/sh", "-c", "printf '%s' " + ShellQuote(word)});
    CHECK(r.exit_code == 0);
    CHECK(r.out == word);
  }
  CHECK(ShellQuote("llm.profile=full") == "llm.profile=full");
}

TEST_CASE("a sweep's jobs run, re-run as no-ops, and report", "[run][sweep][e2e]") {
  TempDir dir;
  WriteSweep(dir,
             "sweep: tiny\nbase: base.yaml\nseeds: 2\nvariants:\n  - {name: ppo}\n"
             "  - {name: rnd, set: {method: random}}\n");
  const auto jobs = mira::test::RunMira({"sweep", "sweep.yaml"}, dir.path());
  REQUIRE(jobs.exit_code == 0);
  const auto lines = mira::test::Lines(jobs.out);
  REQUIRE(lines.size() == 4);
  for (int pass = 0; pass < 2; ++pass) {
    for (const std::string& line : lines) {
      const auto r = mira::test::RunProcess({"/bin/sh", "-c", line}, dir.path());
      INFO(line << "\n" << r.err);
      REQUIRE(r.exit_code == 0);
      // The second pass finds every run finished and leaves it alone.
      if (pass == 1) CHECK(r.err.find("already finished") != std::string::npos);
    }
  }
  for (const char* v : {"ppo", "rnd"}) {
    for (const char* seed : {"seed0", "seed1"}) {
      CHECK(std::filesystem::exists(dir.path() / "runs" / "tiny" / v / seed / "summary.json"));
    }
  }
  const auto report = mira::test::RunMira(
      {"report", "runs/tiny", "--by", "variant", "--format", "csv", "--metric", "final_return"},
      dir.path());
  INFO(report.err);
  REQUIRE(report.exit_code == 0);
  const auto rows = mira::test::Lines(report.out);
  REQUIRE(rows.size() == 3);
  CHECK(rows[0] == "variant,metric,n,total,mean,std,iqm,iqm_low,iqm_high");
  CHECK(rows[1].rfind("ppo,final_return,", 0) == 0);
  CHECK(rows[2].rfind("rnd,final_return,", 0) == 0);
}
