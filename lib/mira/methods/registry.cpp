// Each method of experiment::Methods() with its maker, and evaluation by the method's kind.
#include "mira/methods/registry.h"

#include "mira/core/check.h"
#include "mira/experiment/methods.h"
#include "mira/methods/baselines/hrl.h"
#include "mira/methods/baselines/sole_llm.h"
#include "mira/methods/method.h"
#include "mira/nn/actor_critic.h"
#include "mira/rl/evaluate.h"

namespace mira::methods {
namespace {

struct Maker {
  const char* name;
  std::unique_ptr<Method> (*make)(const experiment::Experiment& x);
};
// One line per entry of experiment::Methods() (tests/methods/registry_test.cpp checks both
// lists agree).
constexpr Maker kMakers[] = {
    {"random", MakeRandom},       {"ppo", MakePpo},
    {"mira", MakeMira},           {"hrl", MakeHrl},
    {"sole_llm", MakeSoleLlm},    {"llm_rs", MakeLlmRs},
    {"llm4teach", MakeLlm4Teach},
};

}  // namespace

bool HasMaker(const std::string& method) {
  for (const Maker& m : kMakers) {
    if (method == m.name) return true;
  }
  return false;
}

std::unique_ptr<Method> MakeMethod(const experiment::Experiment& x) {
  for (const Maker& m : kMakers) {
    if (x.method == m.name) return m.make(x);
  }
  MIRA_CHECK(false, "method '" + x.method + "' passed the schema but has no implementation");
}

std::vector<env::Episode> EvaluateRun(const experiment::Experiment& x,
                                      const std::filesystem::path& run,
                                      const std::string& policy_blob,
                                      const std::vector<uint64_t>& levels,
                                      const rl::EvalOptions& options) {
  switch (experiment::DescribeMethod(x.method).evaluation) {
    case experiment::Evaluation::kPlans: return EvaluateSoleLlm(x, levels, options.episodes, {});
    case experiment::Evaluation::kOptions: return EvaluateHrl(x, run, policy_blob, levels, options);
    case experiment::Evaluation::kPolicy: break;
  }
  nn::ActorCritic net(ModelSpec(x), 0);
  net.Load(policy_blob);
  return rl::Evaluate(net, x.env, x.obs, levels, options);
}

}  // namespace mira::methods
