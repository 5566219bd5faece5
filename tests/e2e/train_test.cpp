// PPO through the real binary: learning signals in the logs, evaluation, determinism, and a run
// killed with SIGKILL and resumed that writes the same rows as one that never stopped.

#include <catch2/catch.hpp>
#include <cstring>
#include <nlohmann/json.hpp>
#include <sstream>

#include "mira/core/csv.h"
#include "support/process.h"
#include "support/tiny_config.h"

namespace fs = std::filesystem;
using mira::test::Lines;
using mira::test::ProgressWithoutTimes;
using mira::test::ReadText;
using mira::test::RunMira;
using mira::test::TempDir;
using mira::test::WriteText;
using nlohmann::json;

namespace {

const mira::test::TinyConfig kTiny{
    .experiment = "tinyppo", .train_levels = 16, .eval_episodes = 20};
const std::string kPpoConfig = kTiny.Yaml();

}  // namespace

TEST_CASE("PPO training fills every train column and evaluates on unseen levels", "[e2e][ppo]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", kPpoConfig);
  const auto r = RunMira({"train", "ppo.yaml"}, dir.path());
  REQUIRE(r.exit_code == 0);
  const fs::path run = dir / "runs/tinyppo/ppo/seed1";
  const auto rows = Lines(ReadText(run / "progress.csv"));
  REQUIRE(rows.size() == 9);
  const auto header = mira::core::ParseCsvLine(rows[0]);
  const auto last = mira::core::ParseCsvLine(rows.back());
  for (size_t i = 0; i < header.size(); ++i) {
    INFO(header[i]);
    CHECK_FALSE(last[i].empty());
  }
  CHECK(std::stod(last[15]) == 0.001);  // train/learning_rate
  CHECK(fs::exists(run / "checkpoints/last.ckpt"));
  CHECK(fs::exists(run / "checkpoints/best.ckpt"));

  // mira eval with no run folder finds runs/latest.
  const auto e = RunMira({"eval", "--seeds", "unseen"}, dir.path());
  REQUIRE(e.exit_code == 0);
  CHECK_THAT(e.out, Catch::Contains("20 episodes (sampled) on 10 unseen levels at 4096 frames"));
  const auto eval_rows = Lines(ReadText(run / "eval/unseen_20ep_sampled_last_4096.csv"));
  REQUIRE(eval_rows.size() == 21);
  CHECK(eval_rows[0] == "episode,level,return,length,success,terminated,truncated");
  CHECK(mira::core::ParseCsvLine(eval_rows[1])[1] == "5000");
  const auto greedy = RunMira({"eval", run.string(), "--greedy", "--seeds", "3-5", "--episodes",
                               "6", "--checkpoint", "best"});
  REQUIRE(greedy.exit_code == 0);
  CHECK_THAT(greedy.out, Catch::Contains("6 episodes (greedy) on 3 levels (seeds 3-5)"));
  // A success interval never goes below 0% (rounding once printed [-0.0%, ...]).
  for (const auto* printed : {&e, &greedy}) {
    INFO(printed->out);
    CHECK_THAT(printed->out, !Catch::Contains("[-"));
  }
  const auto bad = RunMira({"eval", run.string(), "--seeds", "sometimes"});
  CHECK(bad.exit_code == 2);
}

TEST_CASE("every evaluation protocol has its own file, and report uses one protocol and says which",
          "[e2e][ppo][report]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", kPpoConfig);  // eval.episodes: 20, sampled
  REQUIRE(RunMira({"train", "ppo.yaml", "--run-dir", "run"}, dir.path()).exit_code == 0);
  REQUIRE(RunMira({"eval", "run", "--seeds", "unseen"}, dir.path()).exit_code == 0);
  const fs::path sampled = dir / "run/eval/unseen_20ep_sampled_last_4096.csv";
  REQUIRE(fs::exists(sampled));
  const std::string sampled_text = ReadText(sampled);
  // A greedy evaluation with other episodes, and one from the best checkpoint, replace nothing.
  REQUIRE(RunMira({"eval", "run", "--greedy", "--episodes", "5"}, dir.path()).exit_code == 0);
  REQUIRE(
      RunMira({"eval", "run", "--checkpoint", "best", "--episodes", "5"}, dir.path()).exit_code ==
      0);
  CHECK(ReadText(sampled) == sampled_text);
  CHECK(fs::exists(dir / "run/eval/unseen_5ep_greedy_last_4096.csv"));
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir / "run/eval")) files += e.is_regular_file();
  CHECK(files == 3);

  // report's unseen columns use the default protocol's file and say so, whatever came later.
  double mean = 0;
  const auto rows = Lines(sampled_text);
  for (size_t i = 1; i < rows.size(); ++i) mean += std::stod(mira::core::ParseCsvLine(rows[i])[2]);
  mean /= static_cast<double>(rows.size() - 1);
  const auto r =
      RunMira({"report", "run", "--metric", "eval_return", "--format", "csv"}, dir.path());
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.err, Catch::Contains("evaluation protocol unseen_20ep_sampled_last (unseen "
                                    "levels, 20 episodes, sampled actions, last checkpoint") &&
                        Catch::Contains("1 of 1 runs have one"));
  const auto cells = mira::core::ParseCsvLine(Lines(r.out).at(1));
  CHECK(std::stod(cells.at(cells.size() - 5)) == Approx(mean));  // ..., mean, std, iqm, low, high
  // --eval chooses another protocol; a protocol no run has leaves the columns empty.
  const auto greedy = RunMira({"report", "run", "--eval", "unseen_5ep_greedy_last"}, dir.path());
  REQUIRE(greedy.exit_code == 0);
  CHECK_THAT(greedy.out, Catch::Contains("protocol unseen_5ep_greedy_last (unseen levels, 5 "
                                         "episodes, greedy actions"));
  const auto none = RunMira({"report", "run", "--eval", "train_7ep_sampled_last"}, dir.path());
  REQUIRE(none.exit_code == 0);
  CHECK_THAT(none.out, Catch::Contains("0 of 1 runs have one"));
  CHECK(RunMira({"report", "run", "--eval", "greedy"}, dir.path()).exit_code == 2);
}

TEST_CASE("PPO with the same seed and thread count writes identical rows", "[e2e][ppo]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", kPpoConfig);
  REQUIRE(RunMira({"train", "ppo.yaml", "--run-dir", "a"}, dir.path()).exit_code == 0);
  REQUIRE(RunMira({"train", "ppo.yaml", "--run-dir", "b"}, dir.path()).exit_code == 0);
  CHECK(ProgressWithoutTimes(dir / "a/progress.csv") ==
        ProgressWithoutTimes(dir / "b/progress.csv"));
  CHECK(ReadText(dir / "a/episodes.csv") == ReadText(dir / "b/episodes.csv"));
  // The final policies act alike (checkpoints themselves also hold wall-clock time).
  REQUIRE(RunMira({"eval", "a", "--episodes", "10"}, dir.path()).exit_code == 0);
  REQUIRE(RunMira({"eval", "b", "--episodes", "10"}, dir.path()).exit_code == 0);
  CHECK(ReadText(dir / "a/eval/unseen_10ep_sampled_last_4096.csv") ==
        ReadText(dir / "b/eval/unseen_10ep_sampled_last_4096.csv"));
}

TEST_CASE("a PPO run killed with SIGKILL and resumed matches an uninterrupted one", "[e2e][ppo]") {
  TempDir dir;
  mira::test::TinyConfig longer = kTiny;
  longer.total_frames = 30720;
  WriteText(dir / "ppo.yaml", longer.Yaml());
  REQUIRE(RunMira({"train", "ppo.yaml", "--run-dir", "whole"}, dir.path()).exit_code == 0);

  // Kill between checkpoints, once a few iterations are logged.
  REQUIRE(mira::test::RunMiraAndKill({"train", "ppo.yaml", "--run-dir", "killed"}, dir.path(),
                                     "killed/progress.csv", 8));
  REQUIRE_FALSE(fs::exists(dir / "killed/summary.json"));
  const size_t rows_at_kill = Lines(ReadText(dir / "killed/progress.csv")).size();
  REQUIRE(rows_at_kill < 61);

  const auto resumed =
      RunMira({"train", "ppo.yaml", "--run-dir", "killed", "--resume"}, dir.path());
  REQUIRE(resumed.exit_code == 0);
  CHECK_THAT(resumed.err, Catch::Contains("resumed from"));
  CHECK(ProgressWithoutTimes(dir / "killed/progress.csv") ==
        ProgressWithoutTimes(dir / "whole/progress.csv"));
  CHECK(ReadText(dir / "killed/episodes.csv") == ReadText(dir / "whole/episodes.csv"));
  REQUIRE(RunMira({"eval", "killed", "--episodes", "10"}, dir.path()).exit_code == 0);
  REQUIRE(RunMira({"eval", "whole", "--episodes", "10"}, dir.path()).exit_code == 0);
  CHECK(ReadText(dir / "killed/eval/unseen_10ep_sampled_last_30720.csv") ==
        ReadText(dir / "whole/eval/unseen_10ep_sampled_last_30720.csv"));
  // No temporary file is left under a final name, and meta.json is whole.
  CHECK(json::parse(ReadText(dir / "killed/meta.json"))["status"] == "done");
  // tb/ mirrors progress.csv: one event file, made afresh at the resume, with the file-version
  // record and one record per row (none of the steps the resume cut back twice).
  std::vector<fs::path> events;
  for (const auto& e : fs::directory_iterator(dir / "killed/tb")) events.push_back(e.path());
  REQUIRE(events.size() == 1);
  const std::string bytes = ReadText(events[0]);
  size_t at = 0, records = 0;
  while (at + 12 <= bytes.size()) {
    uint64_t n = 0;
    std::memcpy(&n, bytes.data() + at, 8);
    at += 16 + n;
    ++records;
  }
  CHECK(at == bytes.size());
  CHECK(records == 1 + Lines(ReadText(dir / "killed/progress.csv")).size() - 1);
}

TEST_CASE("a diverging PPO run stops with an error naming the iteration", "[e2e][ppo]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", kPpoConfig);
  const auto r = RunMira(
      {"train", "ppo.yaml", "--run-dir", "nan", "--set", "ppo.learning_rate=1e30"}, dir.path());
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Catch::Contains("mira: error: iteration 1: ") && Catch::Contains("not finite"));
  CHECK(json::parse(ReadText(dir / "nan/meta.json"))["status"] == "failed");
  CHECK_FALSE(fs::exists(dir / "nan/summary.json"));
}

TEST_CASE("a checkpoint from another config is refused on resume", "[e2e][ppo]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", kPpoConfig);
  REQUIRE(RunMira({"train", "ppo.yaml", "--run-dir", "r"}, dir.path()).exit_code == 0);
  TempDir other;
  mira::test::TinyConfig seed2 = kTiny;
  seed2.seed = 2;
  WriteText(other / "ppo.yaml", seed2.Yaml());
  REQUIRE(RunMira({"train", "ppo.yaml", "--run-dir", "r"}, other.path()).exit_code == 0);
  // Put the first run's checkpoint into the second (unfinished) run.
  fs::remove(other / "r/summary.json");
  fs::copy_file(dir / "r/checkpoints/last.ckpt", other / "r/checkpoints/last.ckpt",
                fs::copy_options::overwrite_existing);
  const auto r = RunMira({"train", "ppo.yaml", "--run-dir", "r", "--resume"}, other.path());
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Contains("last.ckpt: written with another config"));
  // A corrupt checkpoint is refused with the file named.
  WriteText(other / "r/checkpoints/last.ckpt", "garbage");
  const auto c = RunMira({"train", "ppo.yaml", "--run-dir", "r", "--resume"}, other.path());
  CHECK(c.exit_code == 1);
  CHECK_THAT(c.err, Catch::Contains("checkpoint r/checkpoints/last.ckpt: missing the tag"));
}
