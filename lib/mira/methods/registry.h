// One factory per method, each defined in the method's own file; MakeMethod (method.h) picks one
// by `method`.
#pragma once

#include <memory>

#include "mira/experiment/experiment.h"
#include "mira/methods/method.h"

namespace mira::methods {

std::unique_ptr<Method> MakeRandom(const experiment::Experiment& x);     // random_method.cpp
std::unique_ptr<Method> MakePpo(const experiment::Experiment& x);        // ppo_method.cpp
std::unique_ptr<Method> MakeMira(const experiment::Experiment& x);       // mira.cpp
std::unique_ptr<Method> MakeHrl(const experiment::Experiment& x);        // baselines/hrl.cpp
std::unique_ptr<Method> MakeSoleLlm(const experiment::Experiment& x);    // baselines/sole_llm.cpp
std::unique_ptr<Method> MakeLlmRs(const experiment::Experiment& x);      // baselines/llm_rs.cpp
std::unique_ptr<Method> MakeLlm4Teach(const experiment::Experiment& x);  // baselines/llm4teach.cpp

}  // namespace mira::methods
