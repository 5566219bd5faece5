// What the LLM baselines share (sole_llm, llm_rs, llm4teach, hrl): plans asked per level with the
// verifier's feedback rounds, the MiniGrid env their skills run in, and the world model's
// checkpoint helpers.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mira/core/blob.h"
#include "mira/env/minigrid.h"
#include "mira/experiment/experiment.h"
#include "mira/llm/client.h"
#include "mira/llm/prompts.h"
#include "mira/skills/plan.h"

namespace mira::methods {

void SaveWorld(const skills::WorldModel& world, core::BlobWriter& w);
skills::WorldModel LoadWorld(core::BlobReader& in);

// A MiniGrid env of the experiment's params at the start of `level`; throws core::ConfigError
// for an env without skills (FrozenLake).
std::unique_ptr<env::MiniGridEnv> MakeSkillEnv(const experiment::Experiment& x,
                                               const std::string& method);

// Asks the plan prompt (`llm.plan_prompt`, else <env>.plan.v1.txt) for levels, with feedback.
class LevelPlanner {
 public:
  LevelPlanner(const experiment::Experiment& x, llm::Client& client);

  // One question: the plan from `env`'s current state; `feedback` (the verifier's or the
  // executor's words about `previous`) is added to the prompt when not empty. nullopt when the
  // answer failed screening or did not parse.
  std::optional<skills::Plan> Ask(const env::MiniGridEnv& env, const skills::Plan& previous,
                                  const std::string& feedback);

  // What asking with verification gave.
  struct Verified {
    skills::Plan plan;  // the verified plan, or the valid prefix of the last one
    bool ok = false;    // the whole plan verified
    int questions = 0;  // questions asked (1 + feedback rounds)
  };
  // Asks, verifies on the symbolic simulator and feeds the first failure back, up to `rounds`
  // feedback rounds (LLM-RS).
  Verified AskVerified(const env::MiniGridEnv& env, int rounds, int step_cap);

 private:
  llm::Client& client_;
  llm::PromptTemplate prompt_;
};

}  // namespace mira::methods
