// The mira binary end to end: exit codes, stdout/stderr discipline, run folders and their files.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "mira/core/csv.h"
#include "mira/run/train.h"
#include "support/process.h"

namespace fs = std::filesystem;
using mira::test::Lines;
using mira::test::ProgressWithoutTimes;
using mira::test::ReadText;
using mira::test::RunMira;
using mira::test::TempDir;
using mira::test::WriteText;
using nlohmann::json;

namespace {

// A small, fast experiment: random actions on DoorKey-5x5.
const char* kSmallConfig =
    "experiment: tiny\n"
    "method: random\n"
    "seed: 3\n"
    "env:\n"
    "  name: doorkey\n"
    "  size: 5\n"
    "  num_envs: 4\n"
    "  train_levels: {count: 8, start: 0}\n"
    "eval:\n"
    "  unseen_levels: {count: 8, start: 1000}\n"
    "train:\n"
    "  total_frames: 6000\n"
    "  batch_size: 1000\n";

}  // namespace

TEST_CASE("mira --version prints the version and git sha on stdout", "[e2e]") {
  const auto r = RunMira({"--version"});
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::StartsWith("mira 0.1.0 (git "));
  const auto v = RunMira({"version"});
  CHECK(v.exit_code == 0);
  CHECK_THAT(v.out,
             Catch::StartsWith(r.out.substr(0, r.out.size() - 1)) && Catch::Contains("eigen 3.4"));
}

TEST_CASE("mira --help lists the verbs and each verb has its own help", "[e2e]") {
  const auto r = RunMira({"--help"});
  CHECK(r.exit_code == 0);
  for (const char* verb : {"train", "config", "envs", "version"}) {
    CHECK_THAT(r.out, Catch::Contains(verb));
    const auto h = RunMira({verb, "--help"});
    CHECK(h.exit_code == 0);
    CHECK_THAT(h.out, Catch::Contains("Usage"));
  }
  CHECK_THAT(r.out, Catch::Contains("--log-level") && Catch::Contains("--progress") &&
                        Catch::Contains("--color"));
}

TEST_CASE("usage errors exit with code 2 and say so on stderr", "[e2e]") {
  const auto none = RunMira({});
  CHECK(none.exit_code == 2);
  const auto bogus = RunMira({"frobnicate"});
  CHECK(bogus.exit_code == 2);
  CHECK_FALSE(bogus.err.empty());
  const auto bad_flag = RunMira({"--progress", "sometimes", "version"});
  CHECK(bad_flag.exit_code == 2);
  const auto missing = RunMira({"train"});
  CHECK(missing.exit_code == 2);
  CHECK_THAT(missing.err, Catch::Contains("config"));
}

TEST_CASE("mira config prints the resolved config, which reads back identically", "[e2e]") {
  TempDir dir;
  WriteText(dir / "tiny.yaml", kSmallConfig);
  const auto r = RunMira({"config", (dir / "tiny.yaml").string(), "--set", "seed=11"});
  REQUIRE(r.exit_code == 0);
  CHECK(r.err.empty());
  CHECK_THAT(r.out, Catch::Contains("seed: 11\n") && Catch::Contains("  name: doorkey\n") &&
                        Catch::Contains("  max_steps: 250\n") &&  // the env's own default, resolved
                        Catch::Contains("  obs: symbolic\n") &&
                        Catch::Contains("  stats_window: 100\n"));
  // Keys that do not apply to DoorKey are left out.
  CHECK_THAT(r.out, !Catch::Contains("rivers") && !Catch::Contains("slippery"));
  WriteText(dir / "resolved.yaml", r.out);
  const auto again = RunMira({"config", (dir / "resolved.yaml").string()});
  REQUIRE(again.exit_code == 0);
  CHECK(again.out == r.out);
}

TEST_CASE("mira config --schema prints every key with type and default", "[e2e]") {
  const auto r = RunMira({"config", "--schema"});
  REQUIRE(r.exit_code == 0);
  for (const char* key : {"experiment", "seed", "method", "env.name", "env.size", "env.max_steps",
                          "env.train_levels", "eval.unseen_levels", "train.total_frames"}) {
    CHECK_THAT(r.out, Catch::Contains(key));
  }
  CHECK_THAT(r.out, Catch::Contains("(required)"));
}

TEST_CASE("config errors exit 2 with file, line and key", "[e2e]") {
  TempDir dir;
  WriteText(dir / "bad.yaml", "method: random\nenv:\n  name: doorkey\n  sise: 5\n");
  const auto r = RunMira({"config", (dir / "bad.yaml").string()});
  CHECK(r.exit_code == 2);
  CHECK(r.out.empty());
  CHECK_THAT(r.err, Catch::Contains((dir / "bad.yaml").string() +
                                    ":4:3: unknown key 'env.sise'; did you mean 'env.size'?"));
}

TEST_CASE("env parameters are checked against the chosen env", "[e2e]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: random\nenv:\n  name: doorkey\n  size: 7\n");
  const auto r = RunMira({"config", (dir / "a.yaml").string()});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Contains((dir / "a.yaml").string() + ":4:3: key 'env.size': "));
  WriteText(dir / "b.yaml", "method: random\nenv:\n  name: doorkey\n  rivers: 2\n");
  const auto b = RunMira({"config", (dir / "b.yaml").string()});
  CHECK(b.exit_code == 2);
  CHECK_THAT(b.err, Catch::Contains((dir / "b.yaml").string() +
                                    ":4:3: key 'env.rivers': does not apply to env 'doorkey'"));
  WriteText(dir / "c.yaml", "method: random\nenv:\n  name: doorkey\n  obs: index\n");
  const auto c = RunMira({"config", (dir / "c.yaml").string()});
  CHECK(c.exit_code == 2);
  CHECK_THAT(c.err, Catch::Contains("key 'env.obs': env 'doorkey' has no 'index' observation"));
}

TEST_CASE("training and unseen level seeds must be disjoint", "[e2e]") {
  TempDir dir;
  WriteText(dir / "a.yaml",
            "method: random\nenv:\n  name: doorkey\n  train_levels: {count: 10, start: 0}\n"
            "eval:\n  unseen_levels: [20, 5, 7]\n");
  const auto r = RunMira({"config", (dir / "a.yaml").string()});
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Contains((dir / "a.yaml").string() +
                                    ":6:3: key 'eval.unseen_levels': 2 level seed(s) also in "
                                    "env.train_levels (5, 7)"));
}

TEST_CASE("mira train writes a complete run folder and nothing on stdout", "[e2e]") {
  TempDir dir;
  WriteText(dir / "tiny.yaml", kSmallConfig);
  const auto r = RunMira({"train", "tiny.yaml", "--progress", "plain"}, dir.path());
  REQUIRE(r.exit_code == 0);
  CHECK(r.out.empty());
  CHECK_THAT(r.err, Catch::Contains("done: 6000 frames"));
  const fs::path run = dir / "runs/tiny/random/seed3";
  for (const char* f :
       {"config.yaml", "meta.json", "progress.csv", "episodes.csv", "summary.json"}) {
    CHECK(fs::is_regular_file(run / f));
  }
  for (const char* d : {"eval", "memory", "llm", "checkpoints"}) CHECK(fs::is_directory(run / d));
  CHECK(fs::read_symlink(dir / "runs/latest") == fs::path("tiny/random/seed3"));

  const json meta = json::parse(ReadText(run / "meta.json"));
  CHECK(meta["status"] == "done");
  CHECK(meta["git_sha"].is_string());
  CHECK(meta["argv"] ==
        json({mira::test::MiraBinary().string(), "train", "tiny.yaml", "--progress", "plain"}));
  CHECK(meta["seeds"]["run"] == 3);
  CHECK(meta["seeds"]["train_levels"] == json({{"count", 8}, {"start", 0}}));
  CHECK(meta["seeds"]["unseen_levels"] == json({{"count", 8}, {"start", 1000}}));
  CHECK(meta["config_hash"].get<std::string>().size() == 64);
  CHECK_FALSE(meta["ended_at"].is_null());

  const auto progress = Lines(ReadText(run / "progress.csv"));
  REQUIRE(progress.size() == 7);  // header + 6 iterations of 1000 frames
  CHECK_THAT(progress[0], Catch::StartsWith("time/total_timesteps,time/iterations,time/episodes,"
                                            "time/time_elapsed,time/fps,rollout/ep_rew_mean,"
                                            "rollout/ep_len_mean,rollout/success_rate,"
                                            "train/approx_kl"));
  const auto last = mira::core::ParseCsvLine(progress.back());
  CHECK(last[0] == "6000");
  CHECK(last[1] == "6");
  const double mean_len = std::stod(last[6]);
  CHECK(mean_len > 0);
  CHECK(mean_len <= 250);  // DoorKey-5x5 truncates at 250 steps
  const double success = std::stod(last[7]);
  CHECK(success >= 0.0);
  CHECK(success <= 1.0);

  const auto episodes = Lines(ReadText(run / "episodes.csv"));
  CHECK(episodes[0] ==
        "episode,time/total_timesteps,time/iterations,env,level,return,length,"
        "success,terminated,truncated");
  const json summary = json::parse(ReadText(run / "summary.json"));
  CHECK(summary["status"] == "done");
  CHECK(summary["total_timesteps"] == 6000);
  CHECK(summary["episodes"].get<size_t>() == episodes.size() - 1);
  // Every episode's level is a training level.
  for (size_t i = 1; i < episodes.size(); ++i) {
    const auto cells = mira::core::ParseCsvLine(episodes[i]);
    CHECK(std::stoi(cells[4]) < 8);
  }
  CHECK(ReadText(run / "config.yaml") == RunMira({"config", (dir / "tiny.yaml").string()}).out);
}

TEST_CASE("the same config and seed give the same metrics", "[e2e]") {
  TempDir dir;
  WriteText(dir / "tiny.yaml", kSmallConfig);
  REQUIRE(RunMira({"train", "tiny.yaml", "--run-dir", "a"}, dir.path()).exit_code == 0);
  REQUIRE(RunMira({"train", "tiny.yaml", "--run-dir", "b"}, dir.path()).exit_code == 0);
  REQUIRE(
      RunMira({"train", "tiny.yaml", "--run-dir", "c", "--set", "seed=4"}, dir.path()).exit_code ==
      0);
  CHECK(ProgressWithoutTimes(dir / "a/progress.csv") ==
        ProgressWithoutTimes(dir / "b/progress.csv"));
  CHECK(ReadText(dir / "a/episodes.csv") == ReadText(dir / "b/episodes.csv"));
  CHECK(ReadText(dir / "a/episodes.csv") != ReadText(dir / "c/episodes.csv"));
}

TEST_CASE("run folder states: refuse, resume, overwrite", "[e2e]") {
  TempDir dir;
  WriteText(dir / "tiny.yaml", kSmallConfig);
  const std::vector<std::string> train = {"train", "tiny.yaml", "--run-dir", "run"};
  REQUIRE(RunMira(train, dir.path()).exit_code == 0);
  const std::string first_episodes = ReadText(dir / "run/episodes.csv");

  // Finished: refused without --overwrite; --resume leaves it as it is.
  const auto again = RunMira(train, dir.path());
  CHECK(again.exit_code == 2);
  CHECK_THAT(again.err, Catch::Contains("finished run (summary.json); pass --overwrite"));
  auto resume = train;
  resume.push_back("--resume");
  const auto noop = RunMira(resume, dir.path());
  CHECK(noop.exit_code == 0);
  CHECK_THAT(noop.err, Catch::Contains("already finished"));

  // Unfinished (no summary.json): refused without a flag, finished by --resume.
  fs::remove(dir / "run/summary.json");
  const auto refused = RunMira(train, dir.path());
  CHECK(refused.exit_code == 2);
  CHECK_THAT(refused.err, Catch::Contains("unfinished run; pass --resume"));
  REQUIRE(RunMira(resume, dir.path()).exit_code == 0);
  CHECK(fs::exists(dir / "run/summary.json"));
  CHECK(ReadText(dir / "run/episodes.csv") == first_episodes);
  const json meta = json::parse(ReadText(dir / "run/meta.json"));
  CHECK(meta["resumed_at"].size() == 1);

  // Resuming with another config is refused, naming the run's config.yaml.
  fs::remove(dir / "run/summary.json");
  auto changed = resume;
  changed.insert(changed.end(), {"--set", "train.batch_size=500"});
  const auto mismatch = RunMira(changed, dir.path());
  CHECK(mismatch.exit_code == 2);
  CHECK_THAT(mismatch.err, Catch::Contains("mira: error: run/config.yaml: ") &&
                               Catch::Contains("different config") &&
                               Catch::Contains("train.batch_size (run: 1000, now: 500)"));

  // --overwrite starts again with the new config.
  auto overwrite = changed;
  overwrite.erase(std::find(overwrite.begin(), overwrite.end(), "--resume"));
  overwrite.push_back("--overwrite");
  REQUIRE(RunMira(overwrite, dir.path()).exit_code == 0);
  CHECK(Lines(ReadText(dir / "run/progress.csv")).size() == 13);
  CHECK(json::parse(ReadText(dir / "run/meta.json"))["resumed_at"].empty());

  // --resume and --overwrite together are a usage error.
  auto both = resume;
  both.push_back("--overwrite");
  CHECK(RunMira(both, dir.path()).exit_code == 2);
}

TEST_CASE("a folder that is not a mira run is never emptied, not even with --overwrite", "[e2e]") {
  TempDir dir;
  WriteText(dir / "tiny.yaml", kSmallConfig);
  WriteText(dir / "thesis/thesis.tex", "\\chapter{One}\n");
  WriteText(dir / "thesis/data.csv", "x,y\n1,2\n");
  for (const char* flag : {"--overwrite", "--resume", ""}) {
    INFO("flag " << flag);
    std::vector<std::string> args = {"train", "tiny.yaml", "--run-dir", "thesis"};
    if (*flag) args.push_back(flag);
    const auto r = RunMira(args, dir.path());
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Catch::Contains("run folder thesis is not a mira run folder (no meta.json; "
                                      "it holds data.csv, thesis.tex); nothing was deleted"));
    CHECK_THAT(r.err, !Catch::Contains("unfinished run"));
  }
  CHECK(ReadText(dir / "thesis/thesis.tex") == "\\chapter{One}\n");
  CHECK(ReadText(dir / "thesis/data.csv") == "x,y\n1,2\n");
  size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir / "thesis")) ++entries;
  CHECK(entries == 2);  // nothing written there either
  // An empty folder is used as a new run folder; a mira run is still emptied by --overwrite.
  fs::create_directories(dir / "empty");
  REQUIRE(RunMira({"train", "tiny.yaml", "--run-dir", "empty"}, dir.path()).exit_code == 0);
  CHECK(fs::exists(dir / "empty/summary.json"));
  REQUIRE(
      RunMira({"train", "tiny.yaml", "--run-dir", "empty", "--overwrite"}, dir.path()).exit_code ==
      0);
}

TEST_CASE("resume on a finished run: a no-op with its config, refused with another", "[e2e]") {
  TempDir dir;
  WriteText(dir / "tiny.yaml", kSmallConfig);
  const std::vector<std::string> resume = {"train", "tiny.yaml", "--run-dir", "run", "--resume"};
  REQUIRE(RunMira(resume, dir.path()).exit_code == 0);
  const std::string meta = ReadText(dir / "run/meta.json");
  // The same command again (a sweep submitted twice) does nothing.
  const auto same = RunMira(resume, dir.path());
  CHECK(same.exit_code == 0);
  CHECK_THAT(same.err, Catch::Contains("already finished with this config; nothing to do"));
  // A changed config is refused, naming every key that differs.
  auto changed = resume;
  changed.insert(changed.end(), {"--set", "train.total_frames=8000", "--set", "seed=5"});
  const auto refused = RunMira(changed, dir.path());
  CHECK(refused.exit_code == 2);
  CHECK_THAT(refused.err,
             Catch::Contains("run/config.yaml: the finished run was made with a different config "
                             "(keys that differ: seed (run: 3, now: 5), train.total_frames (run: "
                             "6000, now: 8000))") &&
                 Catch::Contains("--overwrite"));
  CHECK(ReadText(dir / "run/meta.json") == meta);  // left as it was
}

TEST_CASE("runs/latest follows the run started last, also one given with --run-dir", "[e2e]") {
  TempDir dir;
  WriteText(dir / "tiny.yaml", kSmallConfig);
  REQUIRE(RunMira({"train", "tiny.yaml"}, dir.path()).exit_code == 0);
  CHECK(fs::equivalent(dir / "runs/latest", dir / "runs/tiny/random/seed3"));
  REQUIRE(RunMira({"train", "tiny.yaml", "--run-dir", "elsewhere/mine"}, dir.path()).exit_code ==
          0);
  CHECK(fs::equivalent(dir / "runs/latest", dir / "elsewhere/mine"));
  CHECK(fs::read_symlink(dir / "runs/latest").is_relative());
  const fs::path absolute = dir / "abs";
  REQUIRE(RunMira({"train", "tiny.yaml", "--run-dir", absolute.string()}, dir.path()).exit_code ==
          0);
  CHECK(fs::equivalent(dir / "runs/latest", absolute));
  // A finished run resumed as a no-op starts nothing: latest stays where it is.
  REQUIRE(RunMira({"train", "tiny.yaml", "--run-dir", "elsewhere/mine", "--resume"}, dir.path())
              .exit_code == 0);
  CHECK(fs::equivalent(dir / "runs/latest", absolute));
}

TEST_CASE("a runtime failure exits 1, names the problem and marks the run failed", "[e2e]") {
  TempDir dir;
  WriteText(dir / "tiny.yaml", kSmallConfig);
  WriteText(dir / "occupied", "a file where the run folder should be");
  const auto r = RunMira({"train", "tiny.yaml", "--run-dir", "occupied"}, dir.path());
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Catch::Contains("mira: error: run folder occupied exists but is not a folder"));
  // A run whose log cannot be written: progress.csv is a folder.
  REQUIRE(RunMira({"train", "tiny.yaml", "--run-dir", "run"}, dir.path()).exit_code == 0);
  fs::remove(dir / "run/summary.json");
  fs::remove_all(dir / "run/checkpoints");
  fs::remove(dir / "run/progress.csv");
  fs::create_directories(dir / "run/progress.csv");
  const auto broken = RunMira({"train", "tiny.yaml", "--run-dir", "run", "--resume"}, dir.path());
  CHECK(broken.exit_code == 1);
  CHECK_THAT(broken.err, Catch::Contains("progress.csv"));
  const json meta = json::parse(ReadText(dir / "run/meta.json"));
  CHECK(meta["status"] == "failed");
  CHECK_THAT(meta["error"].get<std::string>(), Catch::Contains("progress.csv"));
}

TEST_CASE("SIGINT stops training after an iteration and leaves a resumable run", "[e2e]") {
  TempDir dir;
  std::string config = kSmallConfig;
  config.replace(config.find("total_frames: 6000"), 18, "total_frames: 2000000000");
  WriteText(dir / "long.yaml", config);
  const pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    if (chdir(dir.path().c_str()) != 0) _exit(99);
    const int devnull = open("/dev/null", O_WRONLY);
    if (devnull >= 0) dup2(devnull, STDERR_FILENO);
    execl(mira::test::MiraBinary().c_str(), "mira", "--progress", "none", "train", "long.yaml",
          "--run-dir", "run", static_cast<char*>(nullptr));
    _exit(98);
  }
  // Wait for the first iteration row, then interrupt.
  for (int i = 0; i < 3000; ++i) {
    std::error_code ec;
    if (fs::exists(dir / "run/progress.csv", ec) &&
        Lines(ReadText(dir / "run/progress.csv")).size() >= 2) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(child, SIGINT);
  int status = 0;
  waitpid(child, &status, 0);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 130);
  CHECK_FALSE(fs::exists(dir / "run/summary.json"));
  CHECK(json::parse(ReadText(dir / "run/meta.json"))["status"] == "interrupted");
  const auto refused = RunMira({"train", "long.yaml", "--run-dir", "run"}, dir.path());
  CHECK(refused.exit_code == 2);
}

TEST_CASE("mira envs list names every environment with its parameters", "[e2e]") {
  const auto r = RunMira({"envs", "list"});
  REQUIRE(r.exit_code == 0);
  for (const char* name :
       {"doorkey", "lavacrossing", "redbluedoors", "redball", "distracted_doorkey", "frozenlake"}) {
    CHECK_THAT(r.out, Catch::Contains(name));
  }
  CHECK_THAT(r.out, Catch::Contains("env.size") && Catch::Contains("env.max_steps"));
}

TEST_CASE("mira envs show draws a level, and the same seed draws the same level", "[e2e]") {
  const auto a = RunMira({"envs", "show", "doorkey", "--set", "size=6", "--level", "4"});
  REQUIRE(a.exit_code == 0);
  const auto b = RunMira({"envs", "show", "doorkey", "--set", "env.size=6", "--level", "4"});
  CHECK(a.out == b.out);
  CHECK_THAT(a.out, Catch::StartsWith("doorkey level 4: use the key to open the door and then get "
                                      "to the goal (max_steps 360)"));
  CHECK(Lines(a.out).size() == 8);  // title + 6 rows + the legend
  CHECK_THAT(Lines(a.out).back(),
             Catch::StartsWith("legend: ") && Catch::Contains("V lava") && Catch::Contains("VV"));
  const auto lake = RunMira({"envs", "show", "frozenlake"});
  REQUIRE(lake.exit_code == 0);
  CHECK_THAT(Lines(lake.out).back(), Catch::Contains("H hole"));
  const auto bad = RunMira({"envs", "show", "doorkey", "--set", "size=7"});
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.err, Catch::Contains("--set env.size=7: key 'env.size'"));
  // A negative level seed is refused, not wrapped round to 18446744073709551615.
  const auto negative = RunMira({"envs", "show", "doorkey", "--level", "-1"});
  CHECK(negative.exit_code == 2);
  CHECK(negative.out.empty());
  // An unknown env is named as the user gave it, not as a --set they never typed.
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"envs", "show", "pong"},
        std::vector<std::string>{"bench", "env", "pong", "--steps", "10"}}) {
    const auto unknown = RunMira(args);
    INFO(unknown.err);
    CHECK(unknown.exit_code == 2);
    CHECK_THAT(unknown.err, Catch::Contains("unknown env 'pong'"));
    CHECK_THAT(unknown.err, Catch::Contains("doorkey"));
    CHECK_THAT(unknown.err, !Catch::Contains("--set"));
  }
}

TEST_CASE("mira envs replay passes the golden traces and fails a corrupted one", "[e2e]") {
  const fs::path golden = mira::test::GoldenDir();
  const auto ok = RunMira({"envs", "replay", (golden / "MiniGrid-DoorKey-5x5-v0.jsonl").string()});
  CHECK(ok.exit_code == 0);
  CHECK_THAT(ok.out, Catch::Contains("MiniGrid-DoorKey-5x5-v0.jsonl: 20 passed, 0 failed"));

  // Change one recorded reward: the replay must notice and say where.
  TempDir dir;
  std::string text = ReadText(golden / "MiniGrid-DoorKey-5x5-v0.jsonl");
  const auto lines = Lines(text);
  json episode = json::parse(lines.front());
  auto& steps = episode["steps"];
  REQUIRE(!steps.empty());
  steps[0]["reward"] = 0.5;
  WriteText(dir / "bad.jsonl", episode.dump() + "\n");
  const auto bad = RunMira({"envs", "replay", (dir / "bad.jsonl").string()});
  CHECK(bad.exit_code == 1);
  CHECK_THAT(bad.out, Catch::Contains("0 passed, 1 failed") && Catch::Contains("step 1") &&
                          Catch::Contains("reward"));
}

TEST_CASE("mira bench peak and bench train report the peak, FLOP per frame and the time split",
          "[e2e][bench]") {
  TempDir dir;
  const auto peak = RunMira({"bench", "peak", "--threads", "1", "--seconds", "0.05"}, dir.path());
  REQUIRE(peak.exit_code == 0);
  CHECK_THAT(peak.out, Catch::Contains("GFLOP/s on 1 thread"));
  WriteText(dir / "c.yaml",
            "extends: " + (mira::test::SourceDir() / "configs/doorkey5_ppo.yaml").string() +
                "\ntrain: {batch_size: 512, batch_mode: fragments}\nenv: {num_envs: 8}\n");
  const auto train =
      RunMira({"bench", "train", "c.yaml", "--iterations", "2", "--warmup", "0"}, dir.path());
  REQUIRE(train.exit_code == 0);
  CHECK_THAT(train.out, Catch::Contains("frames/s end to end") &&
                            Catch::Contains("  time: rollout forward ") &&
                            Catch::Contains("backward ") && Catch::Contains("MFLOP per frame") &&
                            Catch::Contains("% of the measured fp32 peak"));
  // The split's shares are shares of one whole.
  const std::string line = train.out.substr(train.out.find("  time: "));
  double sum = 0;
  for (size_t at = line.find('%'); at != std::string::npos && at < line.find('\n');
       at = line.find('%', at + 1)) {
    size_t from = line.rfind(' ', at) + 1;
    sum += std::stod(line.substr(from, at - from));
  }
  CHECK(sum == Approx(100.0).margin(1.0));
}
