// The four LLM baselines through the real binary on DoorKey-5x5 (symbolic, 4 envs, batches of
// 256): each run finishes with its own columns and the llm/* counts its questions imply, the
// episodes it logs carry the env's own return and length, `mira eval` plays it, the same seed
// writes the same rows, a run killed with SIGKILL and resumed writes the rows of one that never
// stopped, and FrozenLake (no skills) is refused naming env.name.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "support/process.h"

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

namespace {

const std::vector<std::string> kBaselines = {"hrl", "llm_rs", "llm4teach", "sole_llm"};

// A tiny config of `method` on `env` ("doorkey": DoorKey-5x5) of `iterations` batches of 256.
std::string BaselineConfig(const std::string& method, int iterations,
                           const std::string& env = "doorkey") {
  std::string c = "experiment: tinybaseline\nmethod: ";
  c += method;
  c += "\nseed: 3\nthreads: 1\nenv:\n  name: ";
  c += env;
  c += "\n";
  if (env == "doorkey") c += "  size: 5\n  obs: symbolic\n";
  c += "  num_envs: 4\n  train_levels: {count: 8, start: 0}\n";
  c += "eval:\n  unseen_levels: {count: 10, start: 5000}\n  episodes: 10\n";
  c += "train:\n  total_frames: ";
  c += std::to_string(256 * iterations);
  c += "\n  batch_size: 256\n  batch_mode: fragments\n  checkpoint_every: 3\n";
  if (method != "sole_llm") {
    c += "ppo:\n  learning_rate: 0.001\n  minibatch_size: 64\n  epochs: 2\n";
  }
  c += "llm:\n  cache_dir: cache\n";
  if (method == "hrl") c += "  offline_queries: 4\n";
  if (method == "llm4teach") c += "llm4teach:\n  samples: 3\n";
  return c;
}

// The method's own columns.
std::vector<std::string> OwnColumns(const std::string& method) {
  if (method == "hrl") {
    return {"hrl/options", "hrl/decisions", "hrl/option_len_mean", "hrl/option_fail_frac"};
  }
  if (method == "llm_rs") {
    return {"llm_rs/levels_planned", "llm_rs/plans_verified", "llm_rs/shaping_mean"};
  }
  if (method == "llm4teach") {
    return {"distill/lambda", "distill/loss", "distill/teacher_frac", "llm4teach/sentences"};
  }
  return {"sole_llm/levels_planned", "sole_llm/replans"};
}

const std::vector<std::string> kLlmColumns = {
    "llm/queries_offline", "llm/queries_online", "llm/completions", "llm/cache_hits",
    "llm/screened_out",    "llm/errors",         "llm/tokens_in",   "llm/tokens_out"};

bool Has(const Csv& csv, const std::string& column) {
  return std::find(csv.header.begin(), csv.header.end(), column) != csv.header.end();
}

// Checks the columns a finished run of `method` wrote against what its questions imply.
void CheckRun(const std::string& method, const fs::path& run) {
  INFO(method);
  const Csv p = ReadCsv(run / "progress.csv");
  REQUIRE(p.rows.size() >= 2);
  for (const auto& c : OwnColumns(method)) {
    INFO(c);
    CHECK(Has(p, c));
  }
  for (const auto& c : kLlmColumns) {
    INFO(c);
    CHECK(Has(p, c));
  }
  const auto last = [&](const std::string& c) { return p.Numbers(c).back(); };
  CHECK(last("llm/errors") == 0);
  CHECK(last("llm/screened_out") == 0);
  const std::vector<double> frames = p.Numbers("time/total_timesteps");
  if (method == "hrl") {
    // Options are asked offline once; an option's mean length is its batch's env steps per
    // decision.
    CHECK(last("llm/queries_offline") == 4);
    CHECK(last("llm/queries_online") == 0);
    const auto options = nlohmann::json::parse(ReadText(run / "hrl/options.json"))["options"];
    CHECK(last("hrl/options") == static_cast<double>(options.size()));
    const std::vector<double> decisions = p.Numbers("hrl/decisions");
    const std::vector<double> len = p.Numbers("hrl/option_len_mean");
    double before = 0;
    for (size_t r = 0; r < p.rows.size(); ++r) {
      CHECK(decisions[r] > 0);
      CHECK(decisions[r] <= frames[r] - before);  // every decision lasts at least a step
      CHECK(len[r] == Approx((frames[r] - before) / decisions[r]));
      CHECK(len[r] >= 1.0);
      before = frames[r];
    }
  } else {
    CHECK(last("llm/queries_offline") == 0);
    CHECK(last("llm/queries_online") > 0);
  }
  if (method == "llm_rs") {
    // The accurate teacher's plans verify at once: one question per level planned.
    const double planned = last("llm_rs/levels_planned");
    CHECK(planned >= 1);
    CHECK(planned <= 8);
    CHECK(last("llm_rs/plans_verified") == planned);
    CHECK(last("llm/queries_online") == planned);
  }
  if (method == "llm4teach") {
    // One question of 3 samples per new sentence; λ_t = 10 − 0.005 t.
    CHECK(last("llm/queries_online") == last("llm4teach/sentences"));
    CHECK(last("llm/completions") == 3 * last("llm/queries_online"));
    const std::vector<double> lambda = p.Numbers("distill/lambda");
    for (size_t r = 0; r < lambda.size(); ++r) {
      CHECK(lambda[r] == Approx(10.0 - 0.005 * static_cast<double>(r)));
    }
  }
  if (method == "sole_llm") {
    CHECK(last("llm/queries_online") == last("sole_llm/levels_planned"));
    CHECK(last("sole_llm/replans") == 0);
    CHECK(last("rollout/success_rate") == 1.0);
  }
  // Episodes carry the env's own return and length in env steps (DoorKey-5x5: 250 steps), never
  // a shaped return or a count of decisions.
  const Csv episodes = ReadCsv(run / "episodes.csv");
  const std::vector<double> ret = episodes.Numbers("return");
  const std::vector<double> length = episodes.Numbers("length");
  const std::vector<double> success = episodes.Numbers("success");
  for (size_t k = 0; k < ret.size(); ++k) {
    INFO("episode " << k + 1);
    CHECK(ret[k] == Approx(success[k] > 0 ? 1.0 - 0.9 * length[k] / 250.0 : 0.0).margin(1e-9));
  }
}

}  // namespace

TEST_CASE("each LLM baseline trains, logs its columns, repeats with its seed and evaluates",
          "[baselines][e2e]") {
  for (const std::string& method : kBaselines) {
    INFO(method);
    TempDir dir;
    WriteText(dir / "run.yaml", BaselineConfig(method, 6));
    const auto a = RunMira({"train", "run.yaml", "--run-dir", "a"}, dir.path());
    INFO(a.err);
    REQUIRE(a.exit_code == 0);
    CHECK(fs::is_directory(dir / "cache"));  // llm.cache_dir, relative to the working folder
    CheckRun(method, dir / "a");
    const auto b = RunMira(
        {"train", "run.yaml", "--run-dir", "b", "--set", "llm.cache_dir=cache_b"}, dir.path());
    REQUIRE(b.exit_code == 0);
    CHECK(ProgressWithoutTimes(dir / "a/progress.csv") ==
          ProgressWithoutTimes(dir / "b/progress.csv"));
    CHECK(ReadText(dir / "a/episodes.csv") == ReadText(dir / "b/episodes.csv"));

    const auto e = RunMira({"eval", "a", "--episodes", "10"}, dir.path());
    INFO(e.err);
    REQUIRE(e.exit_code == 0);
    CHECK_THAT(e.out, Catch::Contains("10 episodes"));
    const double frames = ReadCsv(dir / "a/progress.csv").Numbers("time/total_timesteps").back();
    const fs::path out = dir / "a/eval" /
                         ("unseen_10ep_" + std::string(method == "sole_llm" ? "plans" : "sampled") +
                          "_last_" + std::to_string(static_cast<int64_t>(frames)) + ".csv");
    REQUIRE(fs::exists(out));
    const Csv eval = ReadCsv(out);
    CHECK(eval.rows.size() == 10);
    // The env's own return for the env steps played (HRL: options' steps, not decisions).
    const std::vector<double> ret = eval.Numbers("return");
    const std::vector<double> length = eval.Numbers("length");
    const std::vector<double> success = eval.Numbers("success");
    for (size_t k = 0; k < ret.size(); ++k) {
      CHECK(ret[k] == Approx(success[k] > 0 ? 1.0 - 0.9 * length[k] / 250.0 : 0.0).margin(1e-9));
    }
  }
}

TEST_CASE("each LLM baseline killed with SIGKILL and resumed matches an uninterrupted run",
          "[baselines][e2e]") {
  for (const std::string& method : kBaselines) {
    INFO(method);
    TempDir dir;
    WriteText(dir / "run.yaml", BaselineConfig(method, 30));
    // No response cache: a resumed run asks again what it asked after its last checkpoint, which
    // a cache would answer (more cache hits, fewer provider tokens); without one every column
    // but the wall-clock ones must match.
    const std::vector<std::string> off = {"--set", "llm.cache_mode=off"};
    std::vector<std::string> whole = {"train", "run.yaml", "--run-dir", "whole"};
    whole.insert(whole.end(), off.begin(), off.end());
    REQUIRE(RunMira(whole, dir.path()).exit_code == 0);
    std::vector<std::string> killed = {"train", "run.yaml", "--run-dir", "killed"};
    killed.insert(killed.end(), off.begin(), off.end());
    REQUIRE(RunMiraAndKill(killed, dir.path(), "killed/progress.csv", 8));
    REQUIRE_FALSE(fs::exists(dir / "killed/summary.json"));
    const size_t rows_at_kill = Lines(ReadText(dir / "killed/progress.csv")).size();
    const size_t rows_whole = Lines(ReadText(dir / "whole/progress.csv")).size();
    REQUIRE(rows_at_kill < rows_whole);
    killed.push_back("--resume");
    const auto resumed = RunMira(killed, dir.path());
    INFO(resumed.err);
    REQUIRE(resumed.exit_code == 0);
    CHECK_THAT(resumed.err, Catch::Contains("resumed from"));
    CHECK(ProgressWithoutTimes(dir / "killed/progress.csv") ==
          ProgressWithoutTimes(dir / "whole/progress.csv"));
    CHECK(ReadText(dir / "killed/episodes.csv") == ReadText(dir / "whole/episodes.csv"));
  }
}

TEST_CASE("a FrozenLake config is refused by every skill baseline naming env.name",
          "[baselines][e2e]") {
  for (const std::string& method : kBaselines) {
    INFO(method);
    TempDir dir;
    WriteText(dir / "lake.yaml", BaselineConfig(method, 2, "frozenlake"));
    const auto r = RunMira({"train", "lake.yaml", "--run-dir", "lake"}, dir.path());
    INFO(r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Catch::Contains("env.name"));
    CHECK_THAT(r.err, Catch::Contains("env 'frozenlake' has none"));
  }
}

TEST_CASE("HRL with no offline questions and no primitive actions is refused", "[baselines][e2e]") {
  // The options are the subgoals of the offline answers: with llm.offline_queries at its default
  // 0 the high level has the single option "explore" and can never solve a level, which the run
  // only mentions in an info line. It should stop at the config naming the key.
  TempDir dir;
  std::string config = BaselineConfig("hrl", 2);
  const std::string asked = "  offline_queries: 4\n";
  config.erase(config.find(asked), asked.size());
  WriteText(dir / "hrl.yaml", config);
  const auto r = RunMira({"train", "hrl.yaml", "--run-dir", "run"}, dir.path());
  INFO(r.err);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Contains("llm.offline_queries"));
}
