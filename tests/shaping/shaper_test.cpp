// PhaseRecorder, the StepRecorder MIRA hands PPO: each step's state, subgoal, phase distance and
// level, laid out in the Rollout's order, with the distance searched only where a phase run
// starts.
#include "mira/shaping/shaper.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <vector>

#include "mira/env/subgoal.h"
#include "mira/env/vec_env.h"
#include "mira/nn/actor_critic.h"
#include "mira/rl/ppo.h"

namespace mira::shaping {
namespace {

TEST_CASE("PhaseRecorder lays its steps out as the rollout and searches run starts only",
          "[shaping][shaper]") {
  env::EnvParams params;
  params.name = "doorkey";
  params.size = 5;
  params.max_steps = 12;  // short episodes: several end in each batch
  const std::vector<uint64_t> levels = {0, 1, 2, 3, 4, 5};
  for (rl::BatchMode mode : {rl::BatchMode::kFragments, rl::BatchMode::kCompleteEpisodes}) {
    env::VecEnv envs(params, env::ObsMode::kSymbolic, 4, levels, 1);
    rl::PpoOptions options;
    options.batch_mode = mode;
    options.batch_size = 128;
    options.epochs = 1;
    options.minibatch_size = 64;
    nn::ActorCriticSpec spec;
    spec.num_actions = envs.NumActions();
    rl::PpoAgent agent(options, spec, envs, 3);
    PhaseRecorder recorder;
    rl::IterationHooks hooks;
    hooks.recorder = &recorder;
    std::vector<env::Episode> finished;
    for (int iteration = 0; iteration < 2; ++iteration) {
      agent.Iterate(finished, hooks);
      const rl::Rollout& r = agent.LastRollout();
      REQUIRE(recorder.States().size() == static_cast<size_t>(r.size));
      REQUIRE(recorder.Subgoals().size() == static_cast<size_t>(r.size));
      REQUIRE(recorder.Distances().size() == static_cast<size_t>(r.size));
      REQUIRE(recorder.Levels().size() == static_cast<size_t>(r.size));
      for (int t = 0; t < r.size; ++t) {
        INFO("step " << t);
        const bool run_start = t == 0 || r.env_index[t] != r.env_index[t - 1] ||
                               r.episode_step[t] == 0 ||
                               recorder.Subgoals()[t].stage != recorder.Subgoals()[t - 1].stage;
        CHECK((recorder.Distances()[t] != kDistanceNotComputed) == run_start);
        // Within an env's fragment, a step's state follows from the one before (a turn changes
        // the direction only, a move one cell at most).
        if (!run_start) {
          const env::SymbolicState& a = recorder.States()[t - 1];
          const env::SymbolicState& b = recorder.States()[t];
          CHECK(std::abs(a.x - b.x) + std::abs(a.y - b.y) <= 1);
          CHECK(recorder.Levels()[t] == recorder.Levels()[t - 1]);
        }
        CHECK(std::count(levels.begin(), levels.end(), recorder.Levels()[t]) == 1);
      }
      // The trace the shaper reads is the recorder's and the rollout's together.
      const AgentTrace trace = TraceOf(r, recorder);
      CHECK(trace.Size() == r.size);
      CHECK(trace.states.data() == recorder.States().data());
      CHECK(trace.actions.data() == r.actions.data());
    }
  }
}

}  // namespace
}  // namespace mira::shaping
