// Cross-key checks of an experiment config: one distractor key for every env that has
// distractors (redball's former name hashed as before), and an oracle prior too large to train
// with refused before it is built.
#include "mira/experiment/experiment.h"

#include <catch2/catch.hpp>

#include "mira/core/error.h"
#include "mira/memory/oracle.h"
#include "support/experiment.h"
#include "support/process.h"

using mira::core::ConfigError;
using mira::experiment::Experiment;
using mira::test::LoadExperimentText;
using mira::test::TempDir;

namespace {

std::string ErrorOf(const TempDir& dir, const std::string& yaml,
                    const std::vector<std::string>& sets = {}) {
  try {
    LoadExperimentText(dir, yaml, sets);
  } catch (const ConfigError& e) {
    return e.what();
  }
  FAIL("expected a ConfigError");
  return "";
}

}  // namespace

TEST_CASE("env.num_distractors sets the distractors of redball and of distracted_doorkey",
          "[experiment][config]") {
  TempDir dir;
  const Experiment ball =
      LoadExperimentText(dir, "method: random\nenv:\n  name: redball\n  num_distractors: 2\n");
  CHECK(ball.env.num_distractors == 2);
  const Experiment old_name =
      LoadExperimentText(dir, "method: random\nenv:\n  name: redball\n  num_dists: 2\n");
  CHECK(old_name.env == ball.env);
  CHECK(old_name.config.ToYaml() == ball.config.ToYaml());
  CHECK(LoadExperimentText(dir, "method: random\nenv:\n  name: redball\n").env.num_distractors ==
        7);
  const Experiment ddk = LoadExperimentText(
      dir, "method: random\nenv:\n  name: distracted_doorkey\n  num_distractors: 2\n");
  CHECK(ddk.env.num_distractors == 2);
  CHECK_THAT(ErrorOf(dir, "method: random\nenv:\n  name: redball\n  num_distractors: 11\n"),
             Catch::Contains(":4:3: key 'env.num_distractors': redball num_distractors must be "
                             "between 0 and 10, got 11"));
  CHECK_THAT(ErrorOf(dir, "method: random\nenv:\n  name: doorkey\n  num_distractors: 1\n"),
             Catch::Contains("key 'env.num_distractors': does not apply to env 'doorkey'"));
}

TEST_CASE("redball's distractor count is hashed under its former name env.num_dists",
          "[experiment][config]") {
  TempDir dir;
  Experiment ball =
      LoadExperimentText(dir, "method: random\nenv:\n  name: redball\n  num_distractors: 2\n");
  // Under its own name the hash would differ from the one redball runs recorded before the
  // rename (core's HashAs test: under the former name it is that one).
  const std::string hash = ball.config.Hash();
  ball.config.HashAs("env.num_distractors", "env.num_distractors");
  CHECK(ball.config.Hash() != hash);
  // distracted_doorkey always had the name.
  Experiment ddk = LoadExperimentText(
      dir, "method: random\nenv:\n  name: distracted_doorkey\n  num_distractors: 2\n");
  const std::string ddk_hash = ddk.config.Hash();
  ddk.config.HashAs("env.num_distractors", "env.num_distractors");
  CHECK(ddk.config.Hash() == ddk_hash);
}

TEST_CASE("an oracle prior over too many levels is refused before it is built, with the numbers",
          "[experiment][config]") {
  TempDir dir;
  const std::string base =
      "method: mira\nenv:\n  name: doorkey\n  size: 5\n  train_levels: {count: 1000000, start: "
      "1000000}\nmemory:\n  oracle_from_stage: 0\n";
  const std::string e = ErrorOf(dir, base);
  CHECK_THAT(e, Catch::Contains(":7:3: key 'memory.oracle_from_stage': 0: an oracle prior over "
                                "the 1000000 levels of env.train_levels would hold about "));
  CHECK_THAT(e, Catch::Contains("more than the 50000") &&
                    Catch::Contains("give env.train_levels at most ") &&
                    Catch::Contains("or set memory.oracle_from_stage: -1"));
  // The same on 64 levels (about 300 segments) is a normal run.
  const Experiment ok = LoadExperimentText(dir, base, {"env.train_levels={count: 64, start: 0}"});
  CHECK(ok.train_levels.size() == 64);
  // Fewer segments per level (a later stage) allow more levels: the limit is on segments.
  const std::vector<uint64_t> some = {0, 1, 2, 3, 4, 5, 6, 7};
  mira::memory::OracleOptions from0, from2;
  from2.from_stage = 2;
  CHECK(mira::memory::EstimateOracleSegments(ok.env, some, from2) <
        mira::memory::EstimateOracleSegments(ok.env, some, from0));
}
