// Pieces the LLM baselines share (sole_llm, llm_rs, llm4teach, hrl): plans asked per level with
// the verifier's feedback rounds, the llm/* columns every method reports the same way, and
// checkpoint helpers for plans, counters and world models.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mira/core/blob.h"
#include "mira/env/minigrid.h"
#include "mira/llm/client.h"
#include "mira/llm/prompts.h"
#include "mira/methods/experiment.h"
#include "mira/skills/plan.h"

namespace mira::methods {

// The llm/* columns, the same in every method: questions asked (a cache hit still counts),
// completions obtained, completions the cache answered, questions screened out, provider
// errors, tokens.
const std::vector<std::string>& LlmColumns();
// Appends the values of LlmColumns() to `extra`.
void AppendLlmColumns(const llm::ClientCounters& c, std::vector<double>& extra);
// Adds every counter of `from` to `to` (the latencies aside).
void AddCounters(llm::ClientCounters& to, const llm::ClientCounters& from);
// The counters in a checkpoint blob (LlmColumns() order), and back.
void SaveCounters(const llm::ClientCounters& c, core::BlobWriter& w);
llm::ClientCounters LoadCounters(core::BlobReader& in);

void SaveWorld(const skills::WorldModel& world, core::BlobWriter& w);
skills::WorldModel LoadWorld(core::BlobReader& in);

// A MiniGrid env of the experiment's params at the start of `level`; throws core::ConfigError
// for an env without skills (FrozenLake).
std::unique_ptr<env::MiniGridEnv> MakeSkillEnv(const Experiment& x, const std::string& method);

// Asks the plan prompt (`llm.plan_prompt`, else <env>.plan.v1.txt) for levels, with feedback.
class LevelPlanner {
 public:
  LevelPlanner(const Experiment& x, llm::Client& client);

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
