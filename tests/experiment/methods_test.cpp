// The methods table: one entry per method, the sections they own, their evaluation kinds.
#include "mira/experiment/methods.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <set>
#include <string>
#include <vector>

#include "mira/experiment/experiment.h"

namespace mira::experiment {
namespace {

TEST_CASE("the methods table names each method once, the floor first", "[experiment][methods]") {
  std::set<std::string> names;
  for (const MethodInfo& m : Methods()) {
    INFO(m.name);
    CHECK(names.insert(m.name).second);
    CHECK_FALSE(m.summary.empty());
    CHECK(m.asks_llm != nullptr);
    CHECK(FindMethod(m.name) == &m);
    CHECK(&DescribeMethod(m.name) == &m);
    // A method that trains an actor-critic reads the model and PPO sections.
    if (m.ppo_batches) {
      CHECK(std::count(m.sections.begin(), m.sections.end(), "ppo.") == 1);
      CHECK(std::count(m.sections.begin(), m.sections.end(), "model.") == 1);
    }
  }
  CHECK(Methods().front().name == "random");
  CHECK(FindMethod("nope") == nullptr);
  CHECK(names ==
        std::set<std::string>{"random", "ppo", "mira", "hrl", "sole_llm", "llm_rs", "llm4teach"});
}

TEST_CASE("the method-only sections are the table's, in order, and each holds schema keys",
          "[experiment][methods]") {
  const std::vector<std::string> sections = MethodSections();
  CHECK(sections == std::vector<std::string>{"ppo.", "model.", "memory.", "shaping.", "llm.",
                                             "hrl.", "skills.", "sole_llm.", "llm_rs.",
                                             "llm4teach."});
  for (const std::string& prefix : sections) {
    INFO(prefix);
    bool found = false;
    for (const auto& spec : ExperimentSchema().Keys()) found |= spec.key.rfind(prefix, 0) == 0;
    CHECK(found);
  }
}

TEST_CASE("a method's evaluation kind and LLM use come from the table", "[experiment][methods]") {
  CHECK(DescribeMethod("sole_llm").evaluation == Evaluation::kPlans);
  CHECK(DescribeMethod("hrl").evaluation == Evaluation::kOptions);
  CHECK(DescribeMethod("ppo").evaluation == Evaluation::kPolicy);
  CHECK(DescribeMethod("mira").recorded_bytes_per_step > 0);
  CHECK(DescribeMethod("ppo").recorded_bytes_per_step == 0);
  CHECK_FALSE(DescribeMethod("random").ppo_batches);
  CHECK_FALSE(DescribeMethod("sole_llm").ppo_batches);
  const Experiment x = EnvOnlyExperiment("doorkey", {});
  CHECK_FALSE(DescribeMethod("ppo").asks_llm(x.config));
  CHECK_FALSE(DescribeMethod("random").asks_llm(x.config));
  CHECK(DescribeMethod("llm4teach").asks_llm(x.config));
}

}  // namespace
}  // namespace mira::experiment
