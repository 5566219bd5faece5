#include "mira/methods/baselines/level_planner.h"

#include <stdexcept>

#include "mira/core/error.h"
#include "mira/env/text.h"
#include "mira/llm/answer.h"
#include "mira/methods/llm_setup.h"

namespace mira::methods {

void SaveWorld(const skills::WorldModel& world, core::BlobWriter& w) { w.String(world.Save()); }

skills::WorldModel LoadWorld(core::BlobReader& in) {
  skills::WorldModel world;
  try {
    world.Load(in.String());
  } catch (const std::invalid_argument& e) {
    in.Fail(e.what());
  }
  return world;
}

std::unique_ptr<env::MiniGridEnv> MakeSkillEnv(const experiment::Experiment& x,
                                               const std::string& method) {
  if (!env::DescribeEnv(x.env.name).grid_world) {
    throw core::ConfigError("method '" + method + "' executes MiniGrid skills; env '" + x.env.name +
                            "' has none (env.name)");
  }
  return std::make_unique<env::MiniGridEnv>(x.env);
}

LevelPlanner::LevelPlanner(const experiment::Experiment& x, llm::Client& client)
    : client_(client), prompt_(PlanTemplate(x)) {}

std::optional<skills::Plan> LevelPlanner::Ask(const env::MiniGridEnv& env,
                                              const skills::Plan& previous,
                                              const std::string& feedback) {
  std::string note;
  if (!feedback.empty()) {
    note = "\n\nYour previous plan was: " + skills::PlanText(previous) + ". " + feedback +
           " Give a corrected plan.";
  }
  const std::string text =
      llm::Render(prompt_, {{"level", env::DescribeLevel(env)}, {"feedback", note}});
  const llm::Screened answer =
      client_.Ask(text, prompt_.hash, true, [](const std::string& t, std::string* why) {
        const auto plan = llm::ParsePlanAnswer(t, why);
        return plan ? std::optional<std::string>(skills::PlanText(*plan)) : std::nullopt;
      });
  if (!answer.accepted) return std::nullopt;
  return llm::ParsePlanAnswer(answer.text, nullptr);
}

LevelPlanner::Verified LevelPlanner::AskVerified(const env::MiniGridEnv& env, int rounds,
                                                 int step_cap) {
  Verified out;
  skills::Plan previous;
  std::string feedback;
  for (int round = 0; round <= rounds; ++round) {
    ++out.questions;
    const std::optional<skills::Plan> plan = Ask(env, previous, feedback);
    if (!plan) break;  // screened out: nothing to verify or feed back
    const skills::Verdict v = skills::VerifyPlan(env, *plan, step_cap);
    if (v.ok) {
      out.plan = *plan;
      out.ok = true;
      return out;
    }
    // Keep the steps that held before the failure, in case no later round verifies.
    out.plan.assign(plan->begin(),
                    plan->begin() + std::min<int>(v.failed_step, static_cast<int>(plan->size())));
    previous = *plan;
    feedback = skills::Feedback(*plan, v);
  }
  return out;
}

}  // namespace mira::methods
