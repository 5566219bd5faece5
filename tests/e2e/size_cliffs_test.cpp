// Configs one setting away from a size cliff, through the real binary: a million training
// levels in meta.json, an oracle prior over them, and rollout buffers larger than the machine.
// Each is either cheap or refused up front with the numbers, before a run folder is made.

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "mira/run/train.h"
#include "support/process.h"

namespace fs = std::filesystem;
using mira::test::ReadText;
using mira::test::RunMira;
using mira::test::SourceDir;
using mira::test::TempDir;
using mira::test::WriteText;
using nlohmann::json;

TEST_CASE("a million training levels are recorded in meta.json as their range, not listed",
          "[e2e][size]") {
  TempDir dir;
  WriteText(dir / "million.yaml",
            "method: random\n"
            "env:\n"
            "  name: doorkey\n"
            "  size: 5\n"
            "  num_envs: 4\n"
            "  train_levels: {count: 1000000, start: 1000000}\n"
            "train:\n"
            "  total_frames: 500\n"
            "  batch_size: 500\n");
  const auto r = RunMira({"train", "million.yaml", "--run-dir", "run"}, dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  // Listed, the seeds took 15 MB.
  CHECK(fs::file_size(dir / "run/meta.json") < 4096);
  const json seeds = json::parse(ReadText(dir / "run/meta.json"))["seeds"];
  const std::vector<uint64_t> train = mira::run::LevelSeedsFromJson(seeds["train_levels"]);
  REQUIRE(train.size() == 1000000);
  CHECK(train.front() == 1000000);
  CHECK(train.back() == 1999999);
  const std::vector<uint64_t> unseen = mira::run::LevelSeedsFromJson(seeds["unseen_levels"]);
  REQUIRE(unseen.size() == 100);  // the default, {count: 100, start: 100000}
  CHECK(unseen.front() == 100000);
}

TEST_CASE("an oracle prior over a million levels is refused before it is built, with the numbers",
          "[e2e][size]") {
  TempDir dir;
  // The command: it built 4.8M segments, then trained at 113 frames/s.
  const auto r = RunMira({"train", (SourceDir() / "configs/doorkey5_ppo.yaml").string(), "--set",
                          "method=mira", "--set", "memory.oracle_from_stage=0", "--run-dir", "run"},
                         dir.path(), {}, 60.0);
  INFO(r.err);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Contains("--set memory.oracle_from_stage=0: key "
                                    "'memory.oracle_from_stage'") &&
                        Catch::Contains("1000000 levels of env.train_levels") &&
                        Catch::Contains("more than the 50000") &&
                        Catch::Contains("memory.oracle_from_stage: -1"));
  CHECK_FALSE(fs::exists(dir / "run"));
}

TEST_CASE("rollout buffers larger than the available memory are refused before the run starts",
          "[e2e][size]") {
  TempDir dir;
  // 4096 RGB envs whose episodes may run 10M steps: petabytes of observations.
  WriteText(dir / "huge.yaml",
            "method: ppo\n"
            "env:\n"
            "  name: doorkey\n"
            "  size: 16\n"
            "  obs: rgb\n"
            "  max_steps: 10000000\n");
  const auto r = RunMira({"train", "huge.yaml", "--set", "env.num_envs=4096", "--run-dir", "run"},
                         dir.path(), {}, 60.0);
  INFO(r.err);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Contains("--set env.num_envs=4096: key 'env.num_envs': the rollout "
                                    "buffers alone need up to") &&
                        Catch::Contains("env.num_envs 4096 x env.max_steps 10000000") &&
                        Catch::Contains("lower env.num_envs, env.max_steps or train.batch_size"));
  CHECK_FALSE(fs::exists(dir / "run"));
}
