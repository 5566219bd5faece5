// LLM-RS's PotentialShaper on a real VecEnv of DoorKey-5x5 with the env's own shortest plans,
// driven by scripted and random actions: each step's shaping term against a potential computed
// aside on a shadow copy of every env, the telescoping of the discounted shaping over whole
// episodes (terminated: Φ_T = 0; truncated: Φ_T of the last state), coef as a pure scale, and
// Save/Load continuing with the same outputs.
#include "mira/methods/baselines/llm_rs.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <vector>

#include "methods/baselines/baseline_util.h"
#include "mira/core/blob.h"
#include "mira/core/rng.h"
#include "mira/env/planner.h"
#include "mira/methods/baselines/level_planner.h"
#include "mira/methods/llm_setup.h"
#include "mira/skills/plan.h"

namespace mira::methods {
namespace {

using env::MiniGridEnv;
using skills::Plan;

constexpr double kGamma = 0.9;
constexpr int kEnvs = 4;
constexpr int kMaxSteps = 24;  // short: random and noisy episodes are truncated

// Plans per level: the env's shortest solution from the level's start (with the default step
// limit, so the whole solution), computed once; map nodes stay put for the shaper's pointers.
class LevelPlans {
 public:
  const Plan& For(uint64_t level) {
    auto it = plans_.find(level);
    if (it == plans_.end()) {
      const MiniGridEnv e = test::GridLevel(test::GridParams("doorkey", 5), level);
      it = plans_.emplace(level, skills::ShortestPlan(e)).first;
    }
    return it->second;
  }

 private:
  std::map<uint64_t, Plan> plans_;
};

env::VecEnv MakeEnvs(uint64_t seed) {
  std::vector<uint64_t> levels;
  for (uint64_t s = 0; s < 12; ++s) levels.push_back(s);
  return env::VecEnv(test::GridParams("doorkey", 5, kMaxSteps), env::ObsMode::kSymbolic, kEnvs,
                     levels, seed);
}

// Φ computed aside: the plan's leading steps whose effect has held, in order, over the
// episode so far, as a share of the plan.
struct ReferencePotential {
  const Plan* plan = nullptr;
  int done = 0;
  void Start(const Plan* p, const MiniGridEnv& e) {
    plan = p;
    done = 0;
    Advance(e);
  }
  void Advance(const MiniGridEnv& e) {
    while (done < static_cast<int>(plan->size())) {
      const skills::Skill& s = (*plan)[static_cast<size_t>(done)];
      if (s.kind != skills::SkillKind::kExplore && !skills::SkillDone(s, e)) break;
      ++done;
    }
  }
  double Phi() const {
    return plan->empty() ? 0.0 : static_cast<double>(done) / static_cast<double>(plan->size());
  }
};

// What driving a shaper saw.
struct DriveLog {
  std::vector<double> shaping;  // shaped − env reward, every step of every env in order
  int terminated = 0, truncated = 0, truncated_with_progress = 0, solved = 0;
  int completions = 0;  // steps where a plan step completed (Φ rose)
  double max_phi = 0.0;
};

// Steps `envs` (already reset) `steps` times with `shaper` (started): env i follows the env's
// own solution (env::PlayPlan) except with probability noise[i] of a random action. Checks each
// step and each finished episode against the reference potential.
DriveLog Drive(env::VecEnv& envs, PotentialShaper& shaper, LevelPlans& plans, double coef,
               int steps, uint64_t seed) {
  const std::vector<double> noise = {0.0, 0.15, 0.4, 1.0};
  core::Rng rng(seed);
  std::vector<MiniGridEnv> shadow;
  std::vector<ReferencePotential> ref(kEnvs);
  std::vector<double> sum_f(kEnvs, 0.0), discount(kEnvs, 1.0), phi0(kEnvs, 0.0);
  for (int i = 0; i < kEnvs; ++i) {
    shadow.push_back(static_cast<const MiniGridEnv&>(envs.At(i)));
    ref[i].Start(&plans.For(envs.CurrentLevels()[i]), shadow[i]);
    phi0[i] = ref[i].Phi();
  }
  DriveLog log;
  std::vector<int> actions(kEnvs);
  for (int t = 0; t < steps; ++t) {
    for (int i = 0; i < kEnvs; ++i) {
      const auto plan = env::PlayPlan(shadow[i], 1);
      actions[i] = rng.UniformDouble() < noise[i] || plan.empty()
                       ? static_cast<int>(rng.UniformInt(0, env::kNumMiniGridActions))
                       : plan.front().action;
    }
    envs.Step(actions);
    for (int i = 0; i < kEnvs; ++i) {
      const double r = envs.Rewards()[i];
      const env::EpisodeEnd& end = envs.Ends()[i];
      const float shaped = shaper.Shape(i, static_cast<float>(r), end);
      const double f = (static_cast<double>(shaped) - r) / coef;
      log.shaping.push_back(static_cast<double>(shaped) - r);

      const env::StepResult sr = shadow[i].Step(actions[i]);
      REQUIRE(sr.reward == r);
      REQUIRE((sr.terminated || sr.truncated) == end.finished);
      const double phi = ref[i].Phi();
      const int done_before = ref[i].done;
      ref[i].Advance(shadow[i]);
      const double phi_next = end.terminated ? 0.0 : ref[i].Phi();
      log.max_phi = std::max(log.max_phi, ref[i].Phi());
      INFO("env " << i << " step " << t);
      CHECK(f == Approx(kGamma * phi_next - phi).margin(1e-5));
      if (!end.terminated && ref[i].done > done_before) {
        ++log.completions;
        CHECK(f > 0.0);  // progress: γ(k+1)/n − k/n > 0
      } else if (!end.finished) {
        CHECK(f <= 1e-6);  // no progress: (γ − 1)Φ ≤ 0
      }
      sum_f[i] += discount[i] * f;
      discount[i] *= kGamma;
      if (!end.finished) continue;

      // Σ_t γ^t F_t = γ^T Φ_T − Φ_0 over the episode just ended.
      const double expected = std::pow(kGamma, end.length) * phi_next - phi0[i];
      CHECK(sum_f[i] == Approx(expected).margin(1e-4));
      if (end.terminated) {
        ++log.terminated;
        if (r > 0) ++log.solved;
      } else {
        ++log.truncated;
        if (phi_next > 0) ++log.truncated_with_progress;
      }
      shadow[i] = static_cast<const MiniGridEnv&>(envs.At(i));  // the next episode's start
      ref[i].Start(&plans.For(envs.CurrentLevels()[i]), shadow[i]);
      phi0[i] = ref[i].Phi();
      sum_f[i] = 0.0;
      discount[i] = 1.0;
    }
  }
  return log;
}

}  // namespace

TEST_CASE("LLM-RS shaping telescopes over terminated and truncated DoorKey episodes",
          "[baselines][llm_rs]") {
  LevelPlans plans;
  env::VecEnv envs = MakeEnvs(11);
  PotentialShaper shaper(envs, kGamma, 1.0,
                         [&](uint64_t l) -> const Plan& { return plans.For(l); });
  envs.ResetAll();
  shaper.StartAll();
  const DriveLog log = Drive(envs, shaper, plans, 1.0, 400, 3);
  // Every kind of episode end was seen: solved (Φ_T = 0), truncated halfway along the plan
  // (Φ_T > 0 counts), and plan steps completing on the way.
  CHECK(log.solved > 0);
  CHECK(log.truncated > 0);
  CHECK(log.truncated_with_progress > 0);
  CHECK(log.completions > 0);
  CHECK(log.max_phi >= 2.0 / 3.0);  // key picked up and door opened before the goal
}

TEST_CASE("LLM-RS potential rises by one plan step at the key pickup and the door",
          "[baselines][llm_rs]") {
  // One env on one level, following the env's own solution: Φ goes 0 → 1/3 → 2/3, then the
  // terminal step brings γ·0 − 2/3.
  LevelPlans plans;
  env::VecEnv envs(test::GridParams("doorkey", 5), env::ObsMode::kSymbolic, 1, {4}, 1);
  const Plan& plan = plans.For(4);
  REQUIRE(plan.size() == 3);
  PotentialShaper shaper(envs, kGamma, 1.0,
                         [&](uint64_t l) -> const Plan& { return plans.For(l); });
  envs.ResetAll();
  shaper.StartAll();
  const auto solution = env::PlayPlan(envs.At(0), 1000);
  REQUIRE_FALSE(solution.empty());
  std::vector<double> rises;
  double phi = 0.0;
  for (const auto& step : solution) {
    const int a = step.action;
    const bool had_key = static_cast<const MiniGridEnv&>(envs.At(0)).Carrying().type == env::kKey;
    envs.Step(std::span<const int>(&a, 1));
    const env::EpisodeEnd end = envs.Ends()[0];
    const double f = shaper.Shape(0, static_cast<float>(envs.Rewards()[0]), end) -
                     static_cast<float>(envs.Rewards()[0]);
    if (end.finished) {
      CHECK(end.terminated);
      CHECK(f == Approx(-phi).margin(1e-6));
      break;
    }
    const double next = (f + phi) / kGamma;
    if (next > phi + 1e-6) rises.push_back(next);
    if (!had_key && static_cast<const MiniGridEnv&>(envs.At(0)).Carrying().type == env::kKey) {
      CHECK(next == Approx(1.0 / 3.0).margin(1e-6));
    }
    phi = next;
  }
  REQUIRE(rises.size() == 2);
  CHECK(rises[0] == Approx(1.0 / 3.0).margin(1e-6));
  CHECK(rises[1] == Approx(2.0 / 3.0).margin(1e-6));
}

TEST_CASE("LLM-RS coef scales the shaping term and nothing else", "[baselines][llm_rs]") {
  std::vector<std::vector<double>> shaping;
  for (double coef : {1.0, 2.5}) {
    LevelPlans plans;
    env::VecEnv envs = MakeEnvs(11);
    PotentialShaper shaper(envs, kGamma, coef,
                           [&](uint64_t l) -> const Plan& { return plans.For(l); });
    envs.ResetAll();
    shaper.StartAll();
    shaping.push_back(Drive(envs, shaper, plans, coef, 150, 3).shaping);
  }
  REQUIRE(shaping[0].size() == shaping[1].size());
  int nonzero = 0;
  for (size_t k = 0; k < shaping[0].size(); ++k) {
    CHECK(shaping[1][k] == Approx(2.5 * shaping[0][k]).margin(1e-5));
    nonzero += std::abs(shaping[0][k]) > 1e-6 ? 1 : 0;
  }
  CHECK(nonzero > 0);
}

TEST_CASE("LLM-RS shaper state saved mid-episode continues with the same outputs",
          "[baselines][llm_rs]") {
  LevelPlans plans;
  const auto plan_for = [&](uint64_t l) -> const Plan& { return plans.For(l); };
  env::VecEnv a = MakeEnvs(21);
  PotentialShaper shaper_a(a, kGamma, 1.5, plan_for);
  a.ResetAll();
  shaper_a.StartAll();
  Drive(a, shaper_a, plans, 1.5, 37, 8);  // stops mid-episode with progress made

  core::BlobWriter w("testLRS1", 1);
  shaper_a.Save(w);
  const std::string blob = w.Finish();
  env::VecEnv b = MakeEnvs(999);  // another seed: everything must come from the state
  b.LoadState(a.SaveState());
  PotentialShaper shaper_b(b, kGamma, 1.5, plan_for);
  core::BlobReader in(blob, "testLRS1", 1, "test shaper state");
  shaper_b.Load(in);
  in.ExpectEnd();

  // The same actions from here: scripted ones for two envs, random for the others.
  core::Rng rng(77);
  int finished = 0;
  for (int t = 0; t < 200; ++t) {
    std::vector<int> actions(kEnvs);
    for (int i = 0; i < kEnvs; ++i) {
      const auto plan = env::PlayPlan(a.At(i), 1);
      actions[i] = i < 2 && !plan.empty()
                       ? plan.front().action
                       : static_cast<int>(rng.UniformInt(0, env::kNumMiniGridActions));
    }
    a.Step(actions);
    b.Step(actions);
    for (int i = 0; i < kEnvs; ++i) {
      REQUIRE(a.Ends()[i].finished == b.Ends()[i].finished);
      finished += a.Ends()[i].finished ? 1 : 0;
      const float ra = shaper_a.Shape(i, static_cast<float>(a.Rewards()[i]), a.Ends()[i]);
      const float rb = shaper_b.Shape(i, static_cast<float>(b.Rewards()[i]), b.Ends()[i]);
      INFO("step " << t << " env " << i);
      REQUIRE(ra == rb);
    }
  }
  CHECK(finished > 0);
  CHECK(shaper_a.TakeMeanShaping() != 0.0);
}

TEST_CASE("LLM-RS verifier rounds feed failures back and keep only plans that verify",
          "[baselines][llm_rs]") {
  // The unreliable teacher swaps steps or miscolours objects in some plans; the verifier's
  // feedback is a new question, answered afresh.
  test::TempDir dir;
  const experiment::Experiment x = test::ExperimentFrom(
      dir, test::BaselineYaml("llm_rs", "doorkey", 5), {"llm.profile=unreliable"});
  std::vector<int> verified;
  for (const int rounds : {0, 3}) {
    auto client = MakeLlmClient(x);
    LevelPlanner planner(x, *client);
    int ok = 0, rejected_first = 0;
    for (uint64_t level = 0; level < 30; ++level) {
      const MiniGridEnv e = test::GridLevel(x.env, level);
      const int64_t before = client->Counters().queries_online;
      const LevelPlanner::Verified v = planner.AskVerified(e, rounds, 100);
      INFO("rounds " << rounds << " level " << level << ": " << skills::PlanText(v.plan));
      CHECK(v.questions == client->Counters().queries_online - before);
      CHECK(v.questions >= 1);
      CHECK(v.questions <= 1 + rounds);
      // Checked aside on the symbolic simulator: a verified plan solves the level; otherwise
      // what is kept is the prefix before the failing step, which does not.
      const skills::Verdict check = skills::VerifyPlan(e, v.plan, 100);
      CHECK(check.ok == v.ok);
      if (!v.ok) CHECK(v.questions == 1 + rounds);
      if (v.ok && v.questions == 1) CHECK(v.plan == skills::ShortestPlan(e));
      ok += v.ok ? 1 : 0;
      rejected_first += v.questions > 1 || !v.ok ? 1 : 0;
    }
    CHECK(rejected_first > 0);
    verified.push_back(ok);
  }
  CHECK(verified[0] < 30);
  CHECK(verified[1] > verified[0]);
}

}  // namespace mira::methods
