// The LLM client and prompts an experiment's llm.* keys describe.
#pragma once

#include <memory>

#include "mira/experiment/experiment.h"
#include "mira/llm/client.h"
#include "mira/llm/openai.h"
#include "mira/llm/prompts.h"

namespace mira::methods {

// The provider (simulated teacher with its profile, an OpenAI-compatible server, or replay), the
// cache and the screening settings of llm.*. Throws core::ConfigError for an unusable setting.
std::unique_ptr<llm::Client> MakeLlmClient(const experiment::Experiment& x);
// The experiment whose llm section asks the teacher of the paper's late switch (Q5): x's, with
// llm.switch_profile, llm.switch_screening, llm.switch_confident and llm.switch_wrong_action_rate
// in place of the first teacher's profile, screening, confidence and error rate.
experiment::Experiment LateTeacher(const experiment::Experiment& x);
// The client settings of llm.* (model, temperature, samples, log-probs, screening).
llm::ClientOptions ClientOptionsFor(const experiment::Experiment& x);
// The openai provider's settings of llm.* (llm.provider openai).
llm::OpenAiOptions OpenAiOptionsFor(const experiment::Experiment& x);
// llm.offline_prompt, or the built-in offline template of the env.
llm::PromptTemplate OfflineTemplate(const experiment::Experiment& x);
// llm.online_prompt, or the built-in online template of the env.
llm::PromptTemplate OnlineTemplate(const experiment::Experiment& x);
// llm.plan_prompt, or the built-in plan template of the env (LLM-RS, Sole-LLM, HRL options).
llm::PromptTemplate PlanTemplate(const experiment::Experiment& x);
// llm.teach_prompt, or the built-in next-skill template of the env (LLM4Teach).
llm::PromptTemplate TeachTemplate(const experiment::Experiment& x);
// The first llm.offline_queries training levels.
std::vector<uint64_t> OfflineLevels(const experiment::Experiment& x);
// Checks, without creating a file or sending a request, what MakeLlmClient and the prompt
// templates need: cache settings, the API key variable, the template files named. Throws
// core::ConfigError; `mira train` calls it before it opens a run folder.
void CheckLlmSetup(const experiment::Experiment& x);

}  // namespace mira::methods
