// The memory a run's rollout buffers need, against a slow count of what PPO keeps per step, and
// the refusal when it exceeds what is available.
#include "mira/run/resources.h"

#include <catch2/catch.hpp>

#include "mira/core/error.h"
#include "mira/env/subgoal.h"
#include "support/experiment.h"
#include "support/process.h"

using mira::core::ConfigError;
using mira::experiment::Experiment;
using mira::run::CheckRolloutMemory;
using mira::run::EstimateRolloutMemory;
using mira::test::LoadExperimentText;
using mira::test::TempDir;

namespace {

constexpr uint64_t kGiB = uint64_t{1} << 30;

}  // namespace

TEST_CASE("complete-episode batches count every env's episode to its step limit",
          "[run][resources]") {
  TempDir dir;
  const Experiment x =
      LoadExperimentText(dir,
                         "method: ppo\nenv:\n  name: doorkey\n  obs: rgb\n  max_steps: 300\n"
                         "  num_envs: 4096\ntrain:\n  batch_size: 1024\n");
  const auto m = EstimateRolloutMemory(x);
  CHECK(m.steps == 1024 + 4096 * 300);
  CHECK(m.obs_bytes == 56 * 56 * 3);
  // Per step, kept while collecting and again in the flat batch: the observation and 7 float
  // log-probabilities in each, and at least one 4-byte value, reward and action.
  CHECK(m.bytes_per_step >= 2 * (56 * 56 * 3 + 7 * 4 + 3 * 4));
  CHECK(m.Bytes() > 20 * kGiB);  // what ended in std::bad_alloc
  // Fragments hold the batch only.
  const Experiment f = LoadExperimentText(
      dir,
      "method: ppo\nenv:\n  name: doorkey\n  obs: rgb\n  num_envs: 4096\ntrain:\n"
      "  batch_size: 8192\n  batch_mode: fragments\n");
  CHECK(EstimateRolloutMemory(f).steps == 8192);
  // MIRA records states as well; random actions and executed plans keep no batch.
  const Experiment mira =
      LoadExperimentText(dir, "method: mira\nenv:\n  name: doorkey\n  obs: rgb\n  num_envs: 16\n");
  const Experiment ppo =
      LoadExperimentText(dir, "method: ppo\nenv:\n  name: doorkey\n  obs: rgb\n  num_envs: 16\n");
  CHECK(EstimateRolloutMemory(mira).bytes_per_step >=
        EstimateRolloutMemory(ppo).bytes_per_step +
            2 * (sizeof(mira::env::SymbolicState) + sizeof(mira::env::Subgoal)));
  CHECK(EstimateRolloutMemory(LoadExperimentText(dir, "method: random\nenv:\n  name: doorkey\n"))
            .Bytes() == 0);
}

TEST_CASE("a run whose rollout buffers exceed the available memory is refused with the numbers",
          "[run][resources]") {
  TempDir dir;
  const std::string yaml = "method: ppo\nenv:\n  name: doorkey\n  obs: rgb\n  max_steps: 300\n";
  const Experiment big = LoadExperimentText(dir, yaml, {"env.num_envs=4096"});
  try {
    CheckRolloutMemory(big, 8 * kGiB, "MemAvailable");
    FAIL("expected a ConfigError");
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    CHECK_THAT(m, Catch::StartsWith("--set env.num_envs=4096: key 'env.num_envs': the rollout "
                                    "buffers alone need up to "));
    CHECK_THAT(m, Catch::Contains("more than the 8.0 GiB available (MemAvailable)"));
    CHECK_THAT(m, Catch::Contains("train.batch_size 1024 + env.num_envs 4096 x env.max_steps 300 "
                                  "= 1229824 steps"));
    CHECK_THAT(m, Catch::Contains("9408-byte rgb observations"));
    CHECK_THAT(m, Catch::Contains("lower env.num_envs, env.max_steps or train.batch_size") &&
                      Catch::Contains("env.obs: symbolic"));
  }
  // The same run on a machine that holds it, and the default 16 envs on this one's 8 GiB.
  CHECK_NOTHROW(CheckRolloutMemory(big, 64 * kGiB, "MemAvailable"));
  CHECK_NOTHROW(CheckRolloutMemory(LoadExperimentText(dir, yaml), 8 * kGiB, "MemAvailable"));
  // Fragments: only the batch size matters.
  const Experiment frag =
      LoadExperimentText(dir, yaml + "train:\n  batch_mode: fragments\n  batch_size: 8388608\n");
  try {
    CheckRolloutMemory(frag, 8 * kGiB, "cgroup memory.max");
    FAIL("expected a ConfigError");
  } catch (const ConfigError& e) {
    CHECK_THAT(e.what(), Catch::Contains("key 'train.batch_size'") &&
                             Catch::Contains("(cgroup memory.max)") &&
                             Catch::Contains("fragments batches hold train.batch_size = 8388608 "
                                             "steps"));
  }
}
