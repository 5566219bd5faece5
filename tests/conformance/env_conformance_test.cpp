// One generic test over every registered env (and its main variants): random play with valid
// observations, reset after done, same seed same level, clone equality with identical futures.
#include <catch2/catch.hpp>
#include <set>
#include <string>
#include <vector>

#include "env/env_test_util.h"
#include "mira/core/check.h"
#include "mira/core/rng.h"
#include "mira/env/env.h"
#include "mira/env/frozenlake.h"
#include "mira/env/minigrid.h"
#include "mira/env/render.h"

namespace mira::env {
namespace {

// Every registered env at its defaults, plus the variants the paper and MiniGrid name.
std::vector<EnvParams> Variants() {
  std::vector<EnvParams> list;
  for (const EnvDescription& d : ListEnvs()) {
    EnvParams p;
    p.name = d.name;
    list.push_back(p);
  }
  auto add = [&](const char* name, auto tweak) {
    EnvParams p;
    p.name = name;
    tweak(p);
    list.push_back(p);
  };
  for (int n : {5, 6, 16}) add("doorkey", [n](EnvParams& p) { p.size = n; });
  add("doorkey", [](EnvParams& p) { p.max_steps = 300; });
  add("lavacrossing", [](EnvParams& p) { p.rivers = 3; });
  add("lavacrossing", [](EnvParams& p) { p.size = 11; });
  add("redbluedoors", [](EnvParams& p) { p.size = 8; });
  add("redball", [](EnvParams& p) { p.num_distractors = 0; });
  add("redball", [](EnvParams& p) { p.grey = true; });
  add("distracted_doorkey", [](EnvParams& p) { p.size = 16; });
  add("frozenlake", [](EnvParams& p) { p.size = 4; });
  add("frozenlake", [](EnvParams& p) { p.slippery = false; });
  return list;
}

std::string Name(const EnvParams& p) {
  return p.name + " size " + std::to_string(p.size) + " rivers " + std::to_string(p.rivers) +
         " distractors " + std::to_string(p.num_distractors) + (p.grey ? " grey" : "") +
         (p.slippery ? "" : " not slippery") + " max_steps " + std::to_string(p.max_steps);
}

// Bytes of an observation are codes MiniGrid can produce (or a valid state index).
void CheckObservation(const Env& env, ObsMode mode, const std::vector<uint8_t>& obs) {
  if (mode == ObsMode::kIndex) {
    CHECK(obs[0] < env.Params().size * env.Params().size);
    return;
  }
  if (mode == ObsMode::kRgb) {
    // The picture is exactly the renderer's drawing of the symbolic observation.
    std::vector<uint8_t> symbolic(kSymbolicObsSize);
    std::vector<uint8_t> rgb(kRgbObsSize);
    env.WriteObs(ObsMode::kSymbolic, symbolic.data());
    RenderAgentView(symbolic.data(), rgb.data());
    CHECK(obs == rgb);
    return;
  }
  for (int i = 0; i < kViewSize * kViewSize; ++i) {
    const int type = obs[3 * i];
    const int colour = obs[3 * i + 1];
    const int state = obs[3 * i + 2];
    const bool valid = type <= 9 &&                                  // never the agent code 10
                       colour <= 5 &&                                //
                       (type > 1 || (colour == 0 && state == 0)) &&  // unseen, empty: no colour
                       state <= (type == 4 ? 2 : 0);                 // only doors have a state
    if (!valid)
      FAIL_CHECK("view cell " << i << " encodes " << type << "," << colour << "," << state);
  }
  // The agent's own cell shows the carried object or empty.
  const int agent_type = obs[3 * (3 * kViewSize + 6)];
  CHECK((agent_type == 1 || agent_type == 5 || agent_type == 6 || agent_type == 7));
}

std::vector<uint8_t> Observe(const Env& env, ObsMode mode) {
  std::vector<uint8_t> obs(ObsSize(mode));
  env.WriteObs(mode, obs.data());
  return obs;
}

TEST_CASE("every env plays randomly within its contract", "[conformance][envs]") {
  for (const EnvParams& raw : Variants()) {
    const EnvParams params = ResolveParams(raw);
    const EnvDescription* desc = FindEnv(params.name);
    REQUIRE(desc != nullptr);
    for (const ObsMode mode : desc->obs_modes) {
      INFO(Name(params) << " obs " << ObsModeName(mode));
      auto env = MakeEnv(params);
      CHECK(env->NumActions() == desc->num_actions);
      CHECK(env->MaxSteps() == params.max_steps);
      core::Rng rng(core::DeriveSeed(1, params.name));
      const int total_steps = mode == ObsMode::kRgb ? 600 : 3000;
      uint64_t level = 100;
      env->Reset(level);
      int episodes = 0;
      for (int i = 0; i < total_steps; ++i) {
        const std::vector<uint8_t> obs = Observe(*env, mode);
        CheckObservation(*env, mode, obs);
        CHECK(env->Direction() >= 0);
        CHECK(env->Direction() <= 3);
        const int before = env->StepCount();
        const StepResult r = env->Step(static_cast<int>(rng.UniformInt(0, env->NumActions())));
        CHECK(env->StepCount() == before + 1);
        CHECK(r.reward >= 0.0);
        CHECK(r.reward <= 1.0);
        if (r.reward > 0.0) CHECK(r.terminated);
        CHECK(r.truncated == (env->StepCount() >= env->MaxSteps()));
        CHECK(env->Done() == (r.terminated || r.truncated));
        if (env->Done()) {
          CHECK_THROWS_AS(env->Step(0), core::InternalError);  // stepping a finished episode
          env->Reset(++level);
          CHECK(!env->Done());
          CHECK(env->StepCount() == 0);
          ++episodes;
        }
      }
      if (mode != ObsMode::kRgb) CHECK(episodes > 0);
    }
  }
}

TEST_CASE("every env makes the same level from the same seed and different ones otherwise",
          "[conformance][envs]") {
  for (const EnvParams& params : Variants()) {
    INFO(Name(params));
    const ObsMode mode = FindEnv(params.name)->obs_modes.front();
    auto a = MakeEnv(params);
    auto b = MakeEnv(params);
    std::set<std::string> levels;
    for (uint64_t seed = 0; seed < 12; ++seed) {
      a->Reset(seed);
      // b plays a while first: a level must not depend on what came before.
      b->Reset(seed + 1000);
      for (int t = 0; t < 5 && !b->Done(); ++t) b->Step(t % b->NumActions());
      b->Reset(seed);
      CHECK(a->Ascii() == b->Ascii());
      CHECK(Observe(*a, mode) == Observe(*b, mode));
      CHECK(a->Symbolic() == b->Symbolic());
      CHECK(a->Mission() == b->Mission());
      CHECK(a->Direction() == b->Direction());
      levels.insert(a->Ascii());
    }
    if (params.name == "frozenlake") {
      CHECK(levels.size() == 1);  // the map is fixed
    } else {
      CHECK(levels.size() > 6);
    }
  }
}

TEST_CASE("a clone equals its original and has identical futures", "[conformance][envs]") {
  for (const EnvParams& params : Variants()) {
    INFO(Name(params));
    const ObsMode mode = FindEnv(params.name)->obs_modes.front();
    auto env = MakeEnv(params);
    core::Rng rng(5);
    for (uint64_t level = 0; level < 6; ++level) {
      env->Reset(level);
      const int warmup = static_cast<int>(rng.UniformInt(0, 30));
      for (int t = 0; t < warmup && !env->Done(); ++t) {
        env->Step(static_cast<int>(rng.UniformInt(0, env->NumActions())));
      }
      if (env->Done()) continue;
      auto clone = env->Clone();
      CHECK(clone->Ascii() == env->Ascii());
      CHECK(Observe(*clone, mode) == Observe(*env, mode));
      CHECK(clone->Symbolic() == env->Symbolic());
      CHECK(clone->StepCount() == env->StepCount());
      CHECK(clone->Params() == env->Params());
      for (int t = 0; t < 200 && !env->Done(); ++t) {
        const int action = static_cast<int>(rng.UniformInt(0, env->NumActions()));
        const StepResult x = env->Step(action);
        const StepResult y = clone->Step(action);
        REQUIRE(x.reward == y.reward);
        REQUIRE(x.terminated == y.terminated);
        REQUIRE(x.truncated == y.truncated);
        REQUIRE(Observe(*clone, mode) == Observe(*env, mode));
        REQUIRE(clone->Ascii() == env->Ascii());
      }
    }
  }
}

TEST_CASE("every env's generated levels are solvable", "[conformance][envs]") {
  for (const EnvParams& params : Variants()) {
    INFO(Name(params));
    auto env = MakeEnv(params);
    const int levels = params.size == 16 ? 2 : 8;
    for (uint64_t level = 0; level < static_cast<uint64_t>(levels); ++level) {
      env->Reset(level);
      INFO("level " << level << "\n" << env->Ascii());
      if (const auto* grid = dynamic_cast<const MiniGridEnv*>(env.get())) {
        const int steps = testing::ShortestSolution(*grid);
        CHECK(steps > 0);
        CHECK(steps <= env->MaxSteps());
      } else {
        // FrozenLake: the goal is reachable from the start over the table's support.
        const auto& lake = dynamic_cast<const FrozenLakeEnv&>(*env);
        std::vector<bool> seen(lake.NumStates(), false);
        std::vector<int> queue = {0};
        seen[0] = true;
        for (size_t i = 0; i < queue.size(); ++i) {
          for (int a = 0; a < lake.NumActions(); ++a) {
            for (const FrozenLakeOutcome& o : lake.Transitions(queue[i], a)) {
              if (seen[o.next_state] || o.terminated) {
                seen[o.next_state] = true;
                continue;
              }
              seen[o.next_state] = true;
              queue.push_back(o.next_state);
            }
          }
        }
        CHECK(seen[lake.NumStates() - 1]);
      }
    }
  }
}

}  // namespace
}  // namespace mira::env
