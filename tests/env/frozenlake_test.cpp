// FrozenLake: Gymnasium's transition tables exactly, its maps, limits and slip statistics.
#include "mira/env/frozenlake.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

namespace mira::env {
namespace {

FrozenLakeEnv MakeLake(int side, bool slippery, int max_steps = 0) {
  EnvParams p;
  p.name = "frozenlake";
  p.size = side;
  p.slippery = slippery;
  p.max_steps = max_steps;
  return FrozenLakeEnv(p);
}

TEST_CASE("FrozenLake tables equal Gymnasium's P for both variants", "[env][frozenlake]") {
  const std::string path = std::string(MIRA_GOLDEN_DIR) + "/FrozenLake-v1-8x8-P.json";
  std::ifstream in(path);
  REQUIRE(in.good());  // a missing reference file fails the test
  const nlohmann::json doc = nlohmann::json::parse(in);
  for (const bool slippery : {true, false}) {
    const nlohmann::json& v = doc.at(slippery ? "slippery" : "deterministic");
    const FrozenLakeEnv env = MakeLake(8, slippery);
    const auto& desc = v.at("desc");
    for (int row = 0; row < 8; ++row) CHECK(desc[row].get<std::string>() == FrozenLakeMap(8)[row]);
    const auto& table = v.at("P");
    REQUIRE(table.size() == 64);
    for (int s = 0; s < 64; ++s) {
      for (int a = 0; a < 4; ++a) {
        const auto& want = table[s][a];
        const auto got = env.Transitions(s, a);
        INFO("slippery " << slippery << " P[" << s << "][" << a << "]");
        REQUIRE(got.size() == want.size());
        for (size_t i = 0; i < got.size(); ++i) {
          CHECK(got[i].prob == want[i][0].get<double>());  // bit-exact
          CHECK(got[i].next_state == want[i][1].get<int>());
          CHECK(got[i].reward == want[i][2].get<double>());
          CHECK(got[i].terminated == want[i][3].get<bool>());
        }
      }
    }
  }
}

TEST_CASE("FrozenLake 4x4 uses Gymnasium's standard map", "[env][frozenlake]") {
  FrozenLakeEnv env = MakeLake(4, false);
  CHECK(env.NumStates() == 16);
  CHECK(env.MaxSteps() == 100);
  const std::string map = "SFFFFHFHFFFHHFFG";
  for (int s = 0; s < 16; ++s) CHECK(env.Letter(s) == map[s]);
  // Right, right, down, down, down, right reaches the goal without touching a hole.
  env.Reset(3);
  StepResult r;
  for (int a : {kLakeRight, kLakeRight, kLakeDown, kLakeDown, kLakeDown, kLakeRight}) {
    REQUIRE(!env.Done());
    r = env.Step(a);
  }
  CHECK(env.State() == 15);
  CHECK(r.reward == 1.0);
  CHECK(r.terminated);
  // A move off the board stays put.
  env.Reset(3);
  env.Step(kLakeUp);
  CHECK(env.State() == 0);
  env.Step(kLakeLeft);
  CHECK(env.State() == 0);
  CHECK(env.LastProb() == 1.0);
}

TEST_CASE("FrozenLake truncates at its step limit", "[env][frozenlake]") {
  FrozenLakeEnv env = MakeLake(8, false, 5);
  env.Reset(0);
  StepResult r;
  for (int i = 0; i < 5; ++i) r = env.Step(kLakeUp);  // bump into the top edge
  CHECK(r.truncated);
  CHECK(!r.terminated);
  CHECK(env.Done());
  CHECK(env.StepCount() == 5);
}

TEST_CASE("FrozenLake slips with probability 1/3 each way", "[env][frozenlake]") {
  // From state 9 (row 1, col 1, all neighbours frozen) "down" goes left, down or right.
  FrozenLakeEnv env = MakeLake(8, true);
  int counts[64] = {};
  constexpr int kTrials = 30000;
  for (int i = 0; i < kTrials; ++i) {
    env.Reset(static_cast<uint64_t>(i % 7));
    env.SetState(9, 0);
    env.Step(kLakeDown);
    ++counts[env.State()];
    CHECK((env.LastProb() == 0.3333333333333333 || env.LastProb() == 0.33333333333333337));
  }
  CHECK(counts[8] + counts[17] + counts[10] == kTrials);
  for (int s : {8, 17, 10}) CHECK(std::abs(counts[s] / double(kTrials) - 1.0 / 3.0) < 0.015);
}

TEST_CASE("FrozenLake episodes are reproducible from a fresh env and vary across episodes",
          "[env][frozenlake]") {
  auto play = [](FrozenLakeEnv& env, uint64_t seed) {
    env.Reset(seed);
    std::string trace;
    for (int t = 0; t < 40 && !env.Done(); ++t) {
      env.Step(t % 4 == 0 ? kLakeRight : kLakeDown);
      trace += std::to_string(env.State()) + ",";
    }
    return trace;
  };
  FrozenLakeEnv a = MakeLake(8, true);
  FrozenLakeEnv b = MakeLake(8, true);
  const std::string a1 = play(a, 5);
  CHECK(a1 == play(b, 5));  // same construction, same seed: same episode
  CHECK(play(a, 5) == play(b, 5));
  // The same level seed again gets a fresh slip stream (the episode index moved on) ...
  std::set<std::string> traces;
  for (int i = 0; i < 10; ++i) traces.insert(play(a, 5));
  CHECK(traces.size() > 1);
  // ... and the index can be set back to replay an episode.
  FrozenLakeEnv c = MakeLake(8, true);
  c.SetEpisodeIndex(0);
  CHECK(play(c, 5) == a1);
  // Another dynamics stream (another env of a batch) slips differently on the same episode.
  std::set<std::string> streams;
  for (uint64_t stream = 0; stream < 10; ++stream) {
    FrozenLakeEnv d = MakeLake(8, true);
    d.SetDynamicsStream(stream);
    streams.insert(play(d, 5));
  }
  CHECK(streams.size() > 1);
  CHECK(streams.count(a1) == 1);  // stream 0 is the default
}

TEST_CASE("FrozenLake observation, direction and picture", "[env][frozenlake]") {
  FrozenLakeEnv env = MakeLake(4, false);
  env.Reset(0);
  env.Step(kLakeRight);
  uint8_t obs = 255;
  env.WriteObs(ObsMode::kIndex, &obs);
  CHECK(obs == 1);
  CHECK(env.Direction() == 0);
  CHECK(env.Symbolic().x == 1);
  CHECK(env.Symbolic().y == 0);
  CHECK(env.Ascii() == " S [F] F  F \n F  H  F  H \n F  F  F  H \n H  F  F  G \n");
}

}  // namespace
}  // namespace mira::env
