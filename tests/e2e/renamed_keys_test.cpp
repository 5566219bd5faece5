// One name for one parameter across envs: env.num_distractors for redball as for
// distracted_doorkey, redball's former env.num_dists still read (with one warning), and runs
// recorded under the former name still resume and evaluate.

#include <catch2/catch.hpp>

#include "support/process.h"

namespace fs = std::filesystem;
using mira::test::Lines;
using mira::test::ReadText;
using mira::test::RunMira;
using mira::test::TempDir;
using mira::test::WriteText;

namespace {

// The lines of `text` that contain `part`.
size_t CountLines(const std::string& text, const std::string& part) {
  size_t n = 0;
  for (const std::string& line : Lines(text)) n += line.find(part) != std::string::npos;
  return n;
}

}  // namespace

TEST_CASE("env.num_distractors sets redball's and distracted_doorkey's distractors",
          "[e2e][config]") {
  TempDir dir;
  for (const char* env : {"redball", "distracted_doorkey"}) {
    INFO(env);
    WriteText(dir / "a.yaml",
              std::string("method: random\nenv:\n  name: ") + env + "\n  num_distractors: 3\n");
    const auto r = RunMira({"config", "a.yaml"}, dir.path());
    INFO(r.err);
    CHECK(r.exit_code == 0);
    CHECK_THAT(r.out, Catch::Contains("  num_distractors: 3\n"));
    CHECK_THAT(r.out, !Catch::Contains("num_dists"));
    CHECK_THAT(r.err, !Catch::Contains("deprecated"));
  }
  const auto list = RunMira({"envs", "list"});
  CHECK(list.exit_code == 0);
  CHECK_THAT(list.out, !Catch::Contains("num_dists"));
}

TEST_CASE("redball's former env.num_dists is read as env.num_distractors with one warning line",
          "[e2e][config]") {
  TempDir dir;
  WriteText(dir / "old.yaml", "method: random\nenv:\n  name: redball\n  num_dists: 2\n");
  const auto r = RunMira({"config", "old.yaml"}, dir.path());
  INFO(r.err);
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("  num_distractors: 2\n") && !Catch::Contains("num_dists"));
  CHECK(CountLines(r.err, "num_dists") == 1);
  CHECK_THAT(r.err, Catch::Contains("old.yaml:4:3: 'env.num_dists' is deprecated, read as "
                                    "'env.num_distractors'"));
  // The level is the one the new name draws.
  const auto old_show =
      RunMira({"envs", "show", "redball", "--set", "num_dists=2", "--level", "5"});
  const auto new_show =
      RunMira({"envs", "show", "redball", "--set", "num_distractors=2", "--level", "5"});
  CHECK(old_show.exit_code == 0);
  CHECK(old_show.out == new_show.out);
  CHECK(CountLines(old_show.err, "deprecated") == 1);
  // Both names in one file is one key set twice.
  WriteText(dir / "both.yaml",
            "method: random\nenv:\n  name: redball\n  num_dists: 2\n  num_distractors: 3\n");
  const auto both = RunMira({"config", "both.yaml"}, dir.path());
  CHECK(both.exit_code == 2);
  CHECK_THAT(both.err, Catch::Contains("both.yaml:5:3: 'env.num_distractors' and 'env.num_dists' "
                                       "are one key"));
}

TEST_CASE("a redball run whose config.yaml says num_dists still resumes and evaluates",
          "[e2e][config]") {
  TempDir dir;
  WriteText(dir / "ball.yaml",
            "method: ppo\n"
            "env:\n"
            "  name: redball\n"
            "  num_distractors: 3\n"
            "  num_envs: 4\n"
            "  train_levels: {count: 4, start: 0}\n"
            "eval:\n"
            "  unseen_levels: {count: 4, start: 500}\n"
            "  episodes: 4\n"
            "train:\n"
            "  total_frames: 512\n"
            "  batch_size: 256\n"
            "  batch_mode: fragments\n"
            "ppo:\n"
            "  minibatch_size: 64\n"
            "  epochs: 1\n");
  REQUIRE(RunMira({"train", "ball.yaml", "--run-dir", "run"}, dir.path()).exit_code == 0);
  // What the run folder of a build before the rename holds.
  std::string yaml = ReadText(dir / "run/config.yaml");
  const size_t at = yaml.find("num_distractors: 3");
  REQUIRE(at != std::string::npos);
  yaml.replace(at, std::string("num_distractors").size(), "num_dists");
  WriteText(dir / "run/config.yaml", yaml);

  const auto resume = RunMira({"train", "ball.yaml", "--run-dir", "run", "--resume"}, dir.path());
  INFO(resume.err);
  CHECK(resume.exit_code == 0);
  CHECK_THAT(resume.err, Catch::Contains("already finished with this config"));
  const auto eval = RunMira({"eval", "run", "--seeds", "unseen"}, dir.path());
  INFO(eval.err);
  CHECK(eval.exit_code == 0);
  CHECK_THAT(eval.out, Catch::Contains("4 episodes"));
}
