// VecEnv: automatic reset onto training levels, skipped envs, final observations, and a saved
// state that a fresh VecEnv continues from exactly (slippery FrozenLake included).
#include "mira/env/vec_env.h"

#include <catch2/catch.hpp>
#include <set>

#include "mira/core/error.h"
#include "mira/core/rng.h"

using mira::env::EnvParams;
using mira::env::ObsMode;
using mira::env::VecEnv;

namespace {

EnvParams Params(const std::string& name) {
  EnvParams p;
  p.name = name;
  if (name == "doorkey") p.size = 5;
  return p;
}

ObsMode Mode(const std::string& name) {
  return name == "frozenlake" ? ObsMode::kIndex : ObsMode::kSymbolic;
}

void RandomSteps(VecEnv& envs, mira::core::Rng& rng, int steps) {
  std::vector<int> actions(envs.NumEnvs());
  for (int t = 0; t < steps; ++t) {
    for (auto& a : actions) a = static_cast<int>(rng.UniformInt(0, envs.NumActions()));
    envs.Step(actions);
  }
}

}  // namespace

TEST_CASE("VecEnv resets finished episodes onto training levels and keeps their last view",
          "[env][vecenv]") {
  const std::vector<uint64_t> levels = {3, 7, 11};
  VecEnv envs(Params("doorkey"), ObsMode::kSymbolic, 4, levels, 1);
  envs.ResetAll();
  mira::core::Rng rng(2);
  std::vector<int> actions(4);
  std::set<uint64_t> seen;
  int finished = 0;
  for (int t = 0; t < 3000; ++t) {
    for (auto& a : actions) a = static_cast<int>(rng.UniformInt(0, 7));
    envs.Step(actions);
    for (int i = 0; i < 4; ++i) {
      const auto& e = envs.Ends()[i];
      if (!e.finished) continue;
      ++finished;
      seen.insert(e.level_seed);
      CHECK(e.length <= 250);
      CHECK((e.terminated || e.truncated));
      CHECK(envs.FinalObs(i).size() == 147u);
    }
  }
  CHECK(finished > 10);
  CHECK(seen == std::set<uint64_t>(levels.begin(), levels.end()));
  for (uint64_t level : envs.CurrentLevels())
    CHECK(std::count(levels.begin(), levels.end(), level) == 1);
}

TEST_CASE("a negative action leaves that env untouched", "[env][vecenv]") {
  VecEnv envs(Params("doorkey"), ObsMode::kSymbolic, 2, {5}, 1);
  envs.ResetAll();
  const std::vector<uint8_t> before(envs.Obs().begin(), envs.Obs().begin() + 147);
  std::vector<int> actions = {-1, 0};
  for (int t = 0; t < 10; ++t) envs.Step(actions);
  CHECK(std::equal(before.begin(), before.end(), envs.Obs().begin()));
  CHECK(envs.At(0).StepCount() == 0);
  CHECK(envs.At(1).StepCount() == 10);
}

TEST_CASE("a restored VecEnv continues exactly where the saved one was", "[env][vecenv]") {
  for (const std::string name : {"doorkey", "frozenlake", "redball", "lavacrossing"}) {
    INFO(name);
    const EnvParams p = Params(name);
    VecEnv a(p, Mode(name), 3, {1, 2, 3, 4}, 9);
    a.ResetAll();
    mira::core::Rng rng(4);
    RandomSteps(a, rng, 157);
    const std::string blob = a.GetState().Serialize();

    VecEnv b(p, Mode(name), 3, {1, 2, 3, 4}, 9);
    b.ResetAll();
    b.SetState(mira::env::VecEnvState::Parse(blob));
    CHECK(std::equal(a.Obs().begin(), a.Obs().end(), b.Obs().begin(), b.Obs().end()));
    mira::core::Rng ra(8), rb(8);
    for (int t = 0; t < 400; ++t) {
      RandomSteps(a, ra, 1);
      RandomSteps(b, rb, 1);
      REQUIRE(std::equal(a.Obs().begin(), a.Obs().end(), b.Obs().begin(), b.Obs().end()));
      for (int i = 0; i < 3; ++i) {
        REQUIRE(a.Rewards()[i] == b.Rewards()[i]);
        REQUIRE(a.Ends()[i].finished == b.Ends()[i].finished);
        REQUIRE(a.CurrentLevels()[i] == b.CurrentLevels()[i]);
      }
    }
  }
}

TEST_CASE("a corrupt or mismatched VecEnv state is refused", "[env][vecenv]") {
  VecEnv a(Params("doorkey"), ObsMode::kSymbolic, 3, {1}, 9);
  a.ResetAll();
  std::string blob = a.GetState().Serialize();
  blob[blob.size() / 2] ^= 1;
  CHECK_THROWS_WITH(mira::env::VecEnvState::Parse(blob), Catch::Contains("checksum mismatch"));
  VecEnv b(Params("doorkey"), ObsMode::kSymbolic, 2, {1}, 9);
  CHECK_THROWS_AS(b.SetState(a.GetState()), mira::core::RuntimeError);
}
