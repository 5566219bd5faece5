// Soft logit injection: the penalty lands only on the discouraged actions' logits, lasts at most
// `steps` Bias calls per env, ends in an env once its subgoal stage moves on (a real DoorKey
// VecEnv played by the env's own plans), and its checkpoint blob restores it exactly.
#include "mira/llm/injection.h"

#include <catch2/catch.hpp>
#include <span>
#include <string>
#include <vector>

#include "mira/core/blob.h"
#include "mira/core/error.h"
#include "mira/env/planner.h"
#include "mira/env/subgoal.h"
#include "mira/env/vec_env.h"
#include "mira/nn/optim.h"
#include "mira/rl/ppo.h"

namespace mira::llm {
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

// The earlier behaviour: every env, at most `steps` steps per answer.
InjectionOptions AllEnvs(int steps) {
  InjectionOptions o;
  o.scope = InjectionOptions::Scope::kAllEnvs;
  o.in_loss = false;
  o.max_steps = steps;
  return o;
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
  Injection injection(envs, AllEnvs(10));
  // Before any Start nothing is biased.
  CHECK(Biased(injection, 0) == BaseLogits());
  CHECK(injection.TakeBiasedSteps() == 0);

  injection.Start(0, 0, {2, 5}, 1.5);
  for (int i = 0; i < 2; ++i) CHECK(Biased(injection, i) == Penalised({2, 5}, 1.5));
  CHECK(injection.TakeBiasedSteps() == 2);
}

TEST_CASE("an injection lasts at most `steps` Bias calls, counted per env", "[injection]") {
  env::VecEnv envs = DoorKeyEnvs(3);
  Injection injection(envs, AllEnvs(3));
  injection.Start(0, 0, {0}, 1.0);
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
  Injection injection(envs, AllEnvs(1000));
  // Each env binds the injection to its own stage (the two levels need not start alike).
  const int start_stage = Stage(envs, 0);
  const int other_stage = Stage(envs, 1);
  injection.Start(0, 0, {3}, 2.0);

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
  injection.Start(0, 0, {3}, 2.0);
  CHECK(Biased(injection, 0) == Penalised({3}, 2.0));
  while (Stage(envs, 0) == later_stage) StepOne(envs, 0, PlanAction(envs, 0));
  CHECK(Biased(injection, 0) == BaseLogits());
}

TEST_CASE("a new Start replaces the injection under way", "[injection]") {
  env::VecEnv envs = DoorKeyEnvs(2);
  Injection injection(envs, AllEnvs(2));
  injection.Start(0, 0, {1, 4}, 2.0);
  CHECK(Biased(injection, 0) == Penalised({1, 4}, 2.0));
  CHECK(Biased(injection, 0) == Penalised({1, 4}, 2.0));
  // Other actions, another penalty and a fresh count of steps in every env.
  injection.Start(0, 0, {6}, 0.5);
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
  Injection injection(envs, AllEnvs(7));
  injection.Start(0, 0, {1, 4}, 2.5);
  Biased(injection, 1);
  // Per env: steps left (i32), penalty (f64), subgoal stage at Start (i32), action mask (u32),
  // level of the stage visit and episode step at the last call (u64, i32; situation scope
  // only); then the situation rules: level
  // (u64), stage (i32), mask (u32), penalty now and at the start (f64, f64).
  core::BlobWriter w(kMagic, 1);
  w.U32(2);
  for (int i = 0; i < 2; ++i) {
    w.I32(i == 0 ? 7 : 6);
    w.F64(2.5);
    w.I32(Stage(envs, i));
    w.U32((1u << 1) | (1u << 4));
    w.U64(0);
    w.I32(0);
  }
  w.U32(0);
  CHECK(SaveBlob(injection) == w.Finish());

  InjectionOptions situation;
  situation.half_life = 1000.0;
  Injection rules(envs, situation);
  rules.Start(3, 2, {5}, 2.0);
  rules.Advance(1000);
  core::BlobWriter r(kMagic, 1);
  r.U32(2);
  for (int i = 0; i < 2; ++i) {
    r.I32(0);
    r.F64(0.0);
    r.I32(0);
    r.U32(0);
    r.U64(0);
    r.I32(0);
  }
  r.U32(1);
  r.U64(3);
  r.I32(2);
  r.U32(1u << 5);
  r.F64(1.0);
  r.F64(2.0);
  CHECK(SaveBlob(rules) == r.Finish());
}

TEST_CASE("a loaded injection biases exactly as the saved one would have", "[injection]") {
  env::VecEnv envs = DoorKeyEnvs(3);
  Injection saved(envs, AllEnvs(4));
  saved.Start(0, 0, {0, 2}, 1.25);
  // Env 0 part way through, env 1 over (its stage moved on), env 2 untouched.
  Biased(saved, 0);
  Biased(saved, 0);
  const int stage = Stage(envs, 1);
  while (Stage(envs, 1) == stage) StepOne(envs, 1, PlanAction(envs, 1));
  Biased(saved, 1);
  saved.TakeBiasedSteps();

  Injection loaded(envs, AllEnvs(4));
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
  Injection saved(two, AllEnvs(2));
  saved.Start(0, 0, {5}, 3.0);
  const std::string blob = SaveBlob(saved);

  Injection other(three, AllEnvs(9));
  other.Start(0, 0, {1}, 1.0);
  CHECK_THROWS_AS(LoadBlob(other, blob), core::RuntimeError);
  CHECK_THROWS_WITH(LoadBlob(other, blob), Catch::Contains("another number of envs"));
  // The refused blob changed nothing.
  for (int i = 0; i < 3; ++i) CHECK(Biased(other, i) == Penalised({1}, 1.0));
}

// ---- The situation scope (the default): a level and a plan stage, until the stage is done.

// Envs that all play one DoorKey-5x5 level whose first stage takes a few steps.
env::VecEnv OneLevelEnvs(int num_envs) {
  env::EnvParams p;
  p.name = "doorkey";
  p.size = 5;
  uint64_t level = 0;
  for (;; ++level) {
    REQUIRE(level < 100);
    const auto e = env::MakeEnv(p);
    e->Reset(level);
    if (env::PlanSubgoal(*e).size() >= 3) break;
  }
  env::VecEnv envs(p, env::ObsMode::kSymbolic, num_envs, {level}, 1);
  envs.ResetAll();
  return envs;
}

TEST_CASE(
    "a situation injection biases the asked level's envs in the asked stage, each visit "
    "until the stage is completed",
    "[injection]") {
  env::VecEnv envs = OneLevelEnvs(2);
  const uint64_t level = envs.CurrentLevels()[0];
  REQUIRE(envs.CurrentLevels()[1] == level);
  const int stage = Stage(envs, 0);
  REQUIRE(Stage(envs, 1) == stage);
  Injection injection(envs, InjectionOptions{});
  CHECK(injection.InLoss());
  // Another level or another stage: nothing.
  injection.Start(level + 1, stage, {3}, 2.0);
  injection.Start(level, stage + 1, {3}, 2.0);
  CHECK(Biased(injection, 0) == BaseLogits());
  CHECK(injection.Active() == 2);
  // The asked situation: both envs, for as long as they stay in the stage (no step cap).
  injection.Start(level, stage, {3, 5}, 2.0);
  int steps = 0;
  while (Stage(envs, 0) == stage) {
    REQUIRE(steps < 50);
    CHECK(Biased(injection, 0) == Penalised({3, 5}, 2.0));
    StepOne(envs, 0, PlanAction(envs, 0));
    ++steps;
  }
  CHECK(steps > 1);
  // Env 0 completed the stage: the rule for stage + 1 is the one that applies now.
  CHECK(Biased(injection, 0) == Penalised({3}, 2.0));
  CHECK(Biased(injection, 1) == Penalised({3, 5}, 2.0));
  CHECK(injection.TakeBiasedSteps() == steps + 2);
  // A Start for a situation that has a rule replaces it.
  injection.Start(level, stage, {0}, 1.0);
  CHECK(injection.Active() == 3);
  CHECK(Biased(injection, 1) == Penalised({0}, 1.0));
}

TEST_CASE("a situation injection's step cap counts per stage visit, and its penalty fades",
          "[injection]") {
  env::VecEnv envs = OneLevelEnvs(1);
  const uint64_t level = envs.CurrentLevels()[0];
  const int stage = Stage(envs, 0);
  InjectionOptions o;
  o.max_steps = 2;
  o.half_life = 500.0;
  Injection injection(envs, o);
  injection.Start(level, stage, {4}, 2.0);
  constexpr int kDone = 6;  // does nothing in DoorKey: the stage stays
  CHECK(Biased(injection, 0) == Penalised({4}, 2.0));
  StepOne(envs, 0, kDone);
  CHECK(Biased(injection, 0) == Penalised({4}, 2.0));
  StepOne(envs, 0, kDone);
  REQUIRE(Stage(envs, 0) == stage);
  CHECK(Biased(injection, 0) == BaseLogits());  // this visit's two steps are used up
  // Half-life 500 frames: after 500 the penalty is 1, after 1000 more 0.25.
  injection.Advance(500);
  envs.ResetAll();  // a new episode: a new visit of the stage
  REQUIRE(Stage(envs, 0) == stage);
  CHECK(Biased(injection, 0) == Penalised({4}, 1.0));
  injection.Advance(1000);
  CHECK(Biased(injection, 0) == Penalised({4}, 0.25));
  CHECK(injection.Active() == 1);
  // Faded below a thousandth of its start: gone.
  injection.Advance(5000);
  CHECK(injection.Active() == 0);
  envs.ResetAll();
  CHECK(Biased(injection, 0) == BaseLogits());
}

// A constant bias on one action, in the loss or not.
class ConstantBias final : public rl::ActionBias {
 public:
  explicit ConstantBias(bool in_loss) : in_loss_(in_loss) {}
  void Bias(int, std::span<float> logits) override { logits[2] -= 3.0f; }
  bool InLoss() const override { return in_loss_; }

 private:
  bool in_loss_;
};

TEST_CASE("a bias in the loss makes the ratios compare like with like, outside it PPO distils it",
          "[injection]") {
  env::EnvParams p;
  p.name = "doorkey";
  p.size = 5;
  p.max_steps = 12;
  for (const bool in_loss : {true, false}) {
    INFO("in loss: " << in_loss);
    env::VecEnv envs(p, env::ObsMode::kSymbolic, 4, {0, 1, 2}, 1);
    rl::PpoOptions o;
    o.batch_size = 128;
    o.epochs = 2;
    o.minibatch_size = 64;
    o.lr = nn::LrSchedule::Constant(0.0);  // the network never moves: only the bias differs
    nn::ActorCriticSpec spec;
    spec.num_actions = envs.NumActions();
    rl::PpoAgent agent(o, spec, envs, 3);
    ConstantBias bias(in_loss);
    std::vector<env::Episode> finished;
    const rl::PpoIterationStats s = agent.Iterate(finished, nullptr, &bias);
    const rl::Rollout& r = agent.LastRollout();
    if (in_loss) {
      // The learner is scored as network + bias, the policy that acted: ratio 1 everywhere.
      REQUIRE(r.logit_bias.size() == static_cast<size_t>(r.size) * r.num_actions);
      for (int t = 0; t < r.size; ++t) {
        for (int a = 0; a < r.num_actions; ++a) {
          // What the bias added, up to the rounding of (z - 3) - z.
          CHECK(r.logit_bias[static_cast<size_t>(t) * r.num_actions + a] ==
                Approx(a == 2 ? -3.0 : 0.0).margin(1e-5));
        }
      }
      CHECK(s.approx_kl == Approx(0.0).margin(1e-7));
      CHECK(s.clip_fraction == 0.0);
    } else {
      // The learner without the bias differs from the behaviour policy by it.
      CHECK(r.logit_bias.empty());
      CHECK(s.approx_kl > 0.01);
    }
  }
}

}  // namespace mira::llm
