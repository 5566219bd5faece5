// A full disk (a file-size limit, RLIMIT_FSIZE, with SIGXFSZ ignored: writes fail with EFBIG as
// they would with ENOSPC) and a read-only run folder: a clear error naming the file, exit code 1,
// the last good checkpoint intact, and a later resume that finishes as if nothing had happened.

#include <unistd.h>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "support/process.h"
#include "support/tiny_config.h"

namespace fs = std::filesystem;
using mira::test::ProcessResult;
using mira::test::ProgressWithoutTimes;
using mira::test::ReadText;
using mira::test::RunMira;
using mira::test::RunProcess;
using mira::test::TempDir;
using mira::test::WriteText;
using nlohmann::json;

namespace {

// PPO on DoorKey-5x5: 16 iterations, a checkpoint every 2.
const std::string kConfig =
    mira::test::TinyConfig{
        .experiment = "disk", .seed = 4, .train_levels = 16, .total_frames = 8192}
        .Yaml();

// A run killed (SIGKILL) during iteration 7's rollout, after the checkpoint of iteration 6.
void KilledRun(const TempDir& dir) {
  WriteText(dir / "ppo.yaml", kConfig);
  REQUIRE(RunMira({"train", "ppo.yaml", "--run-dir", "whole"}, dir.path()).exit_code == 0);
  const auto killed =
      RunMira({"train", "ppo.yaml", "--run-dir", "run"}, dir.path(), {"MIRA_CRASH_AT=rollout:400"});
  REQUIRE(killed.exit_code == 128 + 9);
  REQUIRE(fs::exists(dir / "run/checkpoints/last.ckpt"));
}

// Files of a run folder that a failed run must leave as they were: its checkpoints.
std::string Checkpoints(const fs::path& run) {
  return ReadText(run / "checkpoints/last.ckpt") + ReadText(run / "checkpoints/best.ckpt");
}

void ResumeFinishesLikeTheWholeRun(const TempDir& dir) {
  const auto r = RunMira({"train", "ppo.yaml", "--run-dir", "run", "--resume"}, dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(ProgressWithoutTimes(dir / "run/progress.csv") ==
        ProgressWithoutTimes(dir / "whole/progress.csv"));
  CHECK(ReadText(dir / "run/episodes.csv") == ReadText(dir / "whole/episodes.csv"));
}

}  // namespace

TEST_CASE("a full disk stops training with exit 1 naming the file, the checkpoint intact",
          "[e2e][disk]") {
  TempDir dir;
  KilledRun(dir);
  const std::string before = Checkpoints(dir / "run");
  const auto size = fs::file_size(dir / "run/checkpoints/last.ckpt");
  // Files may grow to a quarter of a checkpoint: the logs can, the next checkpoint cannot.
  const std::string blocks = std::to_string(size / 4 / 1024);
  REQUIRE(fs::file_size(dir / "run/progress.csv") < size / 8);
  const ProcessResult r = RunProcess(
      {"/bin/bash", "-c", "trap '' XFSZ; ulimit -f " + blocks + "; exec \"$0\" \"$@\"",
       mira::test::MiraBinary().string(), "train", "ppo.yaml", "--run-dir", "run", "--resume"},
      dir.path(), {"NO_COLOR=1"});
  INFO(r.err);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Catch::Contains("cannot write") && Catch::Contains("last.ckpt") &&
                        Catch::Contains("File too large") &&
                        Catch::Contains("the checkpoint of iteration 6 is intact"));
  CHECK(Checkpoints(dir / "run") == before);
  CHECK(json::parse(ReadText(dir / "run/meta.json"))["status"] == "failed");
  for (const auto& e : fs::recursive_directory_iterator(dir / "run")) {
    CHECK(e.path().filename().string().find(".tmp.") == std::string::npos);
  }
  // With room again, the run resumes from the intact checkpoint and ends as the whole run did.
  ResumeFinishesLikeTheWholeRun(dir);
}

TEST_CASE("a read-only run folder is refused with exit 1 and left untouched", "[e2e][disk]") {
  TempDir dir;
  KilledRun(dir);
  const std::string before = Checkpoints(dir / "run");
  const std::string progress = ReadText(dir / "run/progress.csv");
  std::vector<std::string> argv;
  const auto read_only = fs::perms::owner_write | fs::perms::group_write | fs::perms::others_write;
  if (geteuid() == 0) {
    // Root writes anywhere: run as nobody, from a copy of the binary it can reach (the build
    // folder may sit under a home folder nobody cannot enter).
    fs::copy_file(mira::test::MiraBinary(), dir / "mira");
    fs::permissions(dir.path(), fs::perms::others_exec | fs::perms::others_read,
                    fs::perm_options::add);
    argv = {"/usr/bin/setpriv",     "--reuid=65534", "--regid=65534", "--clear-groups", "--",
            (dir / "mira").string()};
  } else {
    argv = {mira::test::MiraBinary().string()};
  }
  for (const auto& e : fs::recursive_directory_iterator(dir / "run")) {
    fs::permissions(e.path(), read_only, fs::perm_options::remove);
  }
  fs::permissions(dir / "run", read_only, fs::perm_options::remove);
  argv.insert(argv.end(), {"train", "ppo.yaml", "--run-dir", "run", "--resume"});
  const ProcessResult r = RunProcess(argv, dir.path(), {"NO_COLOR=1"});
  INFO(r.err);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Catch::Contains("run") && Catch::Contains("Permission denied"));
  fs::permissions(dir / "run", fs::perms::owner_write, fs::perm_options::add);
  for (const auto& e : fs::recursive_directory_iterator(dir / "run")) {
    fs::permissions(e.path(), fs::perms::owner_write, fs::perm_options::add);
  }
  CHECK(Checkpoints(dir / "run") == before);
  CHECK(ReadText(dir / "run/progress.csv") == progress);
  ResumeFinishesLikeTheWholeRun(dir);
}
