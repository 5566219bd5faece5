// The method `method` names.
#include "mira/methods/registry.h"

#include "mira/core/check.h"
#include "mira/methods/method.h"

namespace mira::methods {

std::unique_ptr<Method> MakeMethod(const experiment::Experiment& x) {
  if (x.method == "random") return MakeRandom(x);
  if (x.method == "ppo") return MakePpo(x);
  if (x.method == "mira") return MakeMira(x);
  if (x.method == "hrl") return MakeHrl(x);
  if (x.method == "sole_llm") return MakeSoleLlm(x);
  if (x.method == "llm_rs") return MakeLlmRs(x);
  if (x.method == "llm4teach") return MakeLlm4Teach(x);
  MIRA_CHECK(false, "method '" + x.method + "' passed the schema but has no implementation");
}

}  // namespace mira::methods
