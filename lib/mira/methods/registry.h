// One factory per method, each defined in the method's own file; MakeMethod (method.h) picks one
// by `method` (the methods themselves are declared in experiment/methods.h). And a run's
// evaluation, by the method's kind.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "mira/experiment/experiment.h"
#include "mira/methods/method.h"
#include "mira/rl/evaluate.h"

namespace mira::methods {

std::unique_ptr<Method> MakeRandom(const experiment::Experiment& x);     // random_method.cpp
std::unique_ptr<Method> MakePpo(const experiment::Experiment& x);        // ppo_method.cpp
std::unique_ptr<Method> MakeMira(const experiment::Experiment& x);       // mira.cpp
std::unique_ptr<Method> MakeHrl(const experiment::Experiment& x);        // baselines/hrl.cpp
std::unique_ptr<Method> MakeSoleLlm(const experiment::Experiment& x);    // baselines/sole_llm.cpp
std::unique_ptr<Method> MakeLlmRs(const experiment::Experiment& x);      // baselines/llm_rs.cpp
std::unique_ptr<Method> MakeLlm4Teach(const experiment::Experiment& x);  // baselines/llm4teach.cpp

// Whether `method` has a maker here.
bool HasMaker(const std::string& method);

// Plays evaluation episodes of a run as its method's Evaluation says: the learned actor-critic
// in `policy_blob`, its options policy (hrl), or the LLM's plans (sole_llm; no blob needed).
std::vector<env::Episode> EvaluateRun(const experiment::Experiment& x,
                                      const std::filesystem::path& run,
                                      const std::string& policy_blob,
                                      const std::vector<uint64_t>& levels,
                                      const rl::EvalOptions& options);

}  // namespace mira::methods
