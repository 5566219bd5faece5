// Soft logit injection: the penalty lands only on the discouraged actions' logits, lasts at most
// `steps` Bias calls per env, ends in an env once its subgoal stage moves on (a real DoorKey
// VecEnv played by the env's own plans), and its checkpoint blob restores it exactly.
#include "mira/methods/injection.h"

#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "mira/core/blob.h"
#include "mira/core/error.h"
#include "mira/env/planner.h"
#include "mira/env/subgoal.h"
#include "mira/env/vec_env.h"

namespace mira::methods {
namespace {

constexpr std::string_view kMagic = "testINJ1";
constexpr int kActions = 7;  // MiniGrid's

env::VecEnv DoorKeyEnvs(int num_envs) {
  env::EnvParams p;
  p.name = "doorkey";
  p.size = 5;
  env::VecEnv envs(p, env::ObsMode::kSymbolic, num_envs, {0, 1, 2, 3}, 1);
  envs.ResetAll();
  return envs;
}

// Distinct logits, so any change is visible.
std::vector<float> BaseLogits() {
  std::vector<float> z(kActions);
  for (int a = 0; a < kActions; ++a) z[a] = 0.25f * static_cast<float>(a) - 0.5f;
  return z;
}

// The logits after one Bias call for env `env`.
std::vector<float> Biased(Injection& injection, int env) {
  std::vector<float> z = BaseLogits();
  injection.Bias(env, z);
  return z;
}

// BaseLogits with `penalty` taken from `actions`, as Bias computes it.
std::vector<float> Penalised(const std::vector<int>& actions, double penalty) {
  std::vector<float> z = BaseLogits();
  for (int a : actions) z[a] -= static_cast<float>(penalty);
  return z;
}

// One step of env `i` alone (the others are left as they are).
void StepOne(env::VecEnv& envs, int i, int action) {
  std::vector<int> actions(envs.NumEnvs(), -1);
  actions[i] = action;
  envs.Step(actions);
  REQUIRE_FALSE(envs.Ends()[i].finished);
}

// The next action of env `i`'s shortest plan for its current subgoal.
int PlanAction(env::VecEnv& envs, int i) {
  const std::vector<int> plan = env::PlanSubgoal(envs.At(i));
  REQUIRE_FALSE(plan.empty());
  return plan.front();
}

int Stage(env::VecEnv& envs, int i) { return env::CurrentSubgoal(envs.At(i)).stage; }

std::string SaveBlob(const Injection& injection) {
  core::BlobWriter w(kMagic, 1);
  injection.Save(w);
  return w.Finish();
}

void LoadBlob(Injection& injection, const std::string& blob) {
  core::BlobReader in(blob, kMagic, 1, "injection test");
  injection.Load(in);
  in.ExpectEnd();
}

}  // namespace

TEST_CASE("an injection subtracts its penalty from the discouraged actions' logits only",
          "[injection]") {
  env::VecEnv envs = DoorKeyEnvs(2);
  Injection injection(envs);
  // Before any Start nothing is biased.
  CHECK(Biased(injection, 0) == BaseLogits());
  CHECK(injection.TakeBiasedSteps() == 0);

  injection.Start({2, 5}, 1.5, 10);
  for (int i = 0; i < 2; ++i) CHECK(Biased(injection, i) == Penalised({2, 5}, 1.5));
  CHECK(injection.TakeBiasedSteps() == 2);
}

TEST_CASE("an injection lasts at most `steps` Bias calls, counted per env", "[injection]") {
  env::VecEnv envs = DoorKeyEnvs(3);
  Injection injection(envs);
  injection.Start({0}, 1.0, 3);
  for (int t = 0; t < 5; ++t) {
    INFO("call " << t);
    CHECK(Biased(injection, 0) == (t < 3 ? Penalised({0}, 1.0) : BaseLogits()));
  }
  // Env 0 used up its steps; envs 1 and 2 still have all of theirs.
  CHECK(Biased(injection, 1) == Penalised({0}, 1.0));
  for (int t = 0; t < 4; ++t) {
    INFO("call " << t);
    CHECK(Biased(injection, 2) == (t < 3 ? Penalised({0}, 1.0) : BaseLogits()));
  }
  CHECK(injection.TakeBiasedSteps() == 3 + 1 + 3);
  CHECK(injection.TakeBiasedSteps() == 0);  // taking resets the count
  CHECK(Biased(injection, 1) == Penalised({0}, 1.0));
  CHECK(injection.TakeBiasedSteps() == 1);
}

TEST_CASE("an injection ends in an env as soon as that env's subgoal stage changes",
          "[injection]") {
  env::VecEnv envs = DoorKeyEnvs(2);
  Injection injection(envs);
  // Each env binds the injection to its own stage (the two levels need not start alike).
  const int start_stage = Stage(envs, 0);
  const int other_stage = Stage(envs, 1);
  injection.Start({3}, 2.0, 1000);

  // Env 0 follows its plan; the penalty holds on every step taken in the starting stage.
  int steps = 0;
  while (Stage(envs, 0) == start_stage) {
    REQUIRE(steps < 50);
    CHECK(Biased(injection, 0) == Penalised({3}, 2.0));
    StepOne(envs, 0, PlanAction(envs, 0));
    ++steps;
  }
  CHECK(steps > 0);
  CHECK(injection.TakeBiasedSteps() == steps);
  // The first call in the next stage already goes unbiased, and the injection stays over.
  CHECK(Biased(injection, 0) == BaseLogits());
  CHECK(Biased(injection, 0) == BaseLogits());
  CHECK(injection.TakeBiasedSteps() == 0);
  // Env 1 has not moved: its injection is untouched.
  REQUIRE(Stage(envs, 1) == other_stage);
  CHECK(Biased(injection, 1) == Penalised({3}, 2.0));

  // Play on until the key is picked up (past stage 1): a new Start binds to the stage then.
  while (Stage(envs, 0) <= 1) StepOne(envs, 0, PlanAction(envs, 0));
  const int later_stage = Stage(envs, 0);
  CHECK(later_stage > start_stage);
  injection.Start({3}, 2.0, 1000);
  CHECK(Biased(injection, 0) == Penalised({3}, 2.0));
  while (Stage(envs, 0) == later_stage) StepOne(envs, 0, PlanAction(envs, 0));
  CHECK(Biased(injection, 0) == BaseLogits());
}

TEST_CASE("a new Start replaces the injection under way", "[injection]") {
  env::VecEnv envs = DoorKeyEnvs(2);
  Injection injection(envs);
  injection.Start({1, 4}, 2.0, 5);
  CHECK(Biased(injection, 0) == Penalised({1, 4}, 2.0));
  CHECK(Biased(injection, 0) == Penalised({1, 4}, 2.0));
  // Other actions, another penalty and a fresh count of steps in every env.
  injection.Start({6}, 0.5, 2);
  for (int i = 0; i < 2; ++i) {
    INFO("env " << i);
    CHECK(Biased(injection, i) == Penalised({6}, 0.5));
    CHECK(Biased(injection, i) == Penalised({6}, 0.5));
    CHECK(Biased(injection, i) == BaseLogits());
  }
  CHECK(injection.TakeBiasedSteps() == 2 + 4);
}

TEST_CASE("an injection's checkpoint keeps its byte layout", "[injection]") {
  env::VecEnv envs = DoorKeyEnvs(2);
  Injection injection(envs);
  injection.Start({1, 4}, 2.5, 7);
  Biased(injection, 1);
  // Per env: steps left (i32), penalty (f64), subgoal stage at Start (i32), action mask (u32).
  core::BlobWriter w(kMagic, 1);
  w.U32(2);
  for (int i = 0; i < 2; ++i) {
    w.I32(i == 0 ? 7 : 6);
    w.F64(2.5);
    w.I32(Stage(envs, i));
    w.U32((1u << 1) | (1u << 4));
  }
  CHECK(SaveBlob(injection) == w.Finish());
}

TEST_CASE("a loaded injection biases exactly as the saved one would have", "[injection]") {
  env::VecEnv envs = DoorKeyEnvs(3);
  Injection saved(envs);
  saved.Start({0, 2}, 1.25, 4);
  // Env 0 part way through, env 1 over (its stage moved on), env 2 untouched.
  Biased(saved, 0);
  Biased(saved, 0);
  const int stage = Stage(envs, 1);
  while (Stage(envs, 1) == stage) StepOne(envs, 1, PlanAction(envs, 1));
  Biased(saved, 1);
  saved.TakeBiasedSteps();

  Injection loaded(envs);
  LoadBlob(loaded, SaveBlob(saved));
  for (int t = 0; t < 6; ++t) {
    for (int i = 0; i < 3; ++i) {
      INFO("call " << t << " env " << i);
      CHECK(Biased(loaded, i) == Biased(saved, i));
    }
  }
  const int64_t biased = saved.TakeBiasedSteps();
  CHECK(biased == 2 + 0 + 4);
  CHECK(loaded.TakeBiasedSteps() == biased);
}

TEST_CASE("an injection refuses a checkpoint for another number of envs", "[injection]") {
  env::VecEnv two = DoorKeyEnvs(2);
  env::VecEnv three = DoorKeyEnvs(3);
  Injection saved(two);
  saved.Start({5}, 3.0, 2);
  const std::string blob = SaveBlob(saved);

  Injection other(three);
  other.Start({1}, 1.0, 9);
  CHECK_THROWS_AS(LoadBlob(other, blob), core::RuntimeError);
  CHECK_THROWS_WITH(LoadBlob(other, blob), Catch::Contains("another number of envs"));
  // The refused blob changed nothing.
  for (int i = 0; i < 3; ++i) CHECK(Biased(other, i) == Penalised({1}, 1.0));
}

}  // namespace mira::methods
