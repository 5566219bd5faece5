#include "mira/methods/baseline_parts.h"

#include <array>
#include <stdexcept>

#include "mira/core/error.h"
#include "mira/env/text.h"
#include "mira/llm/answer.h"
#include "mira/methods/llm_setup.h"

namespace mira::methods {

const std::vector<std::string>& LlmColumns() {
  static const std::vector<std::string> columns = {
      "llm/queries_offline", "llm/queries_online", "llm/completions", "llm/cache_hits",
      "llm/screened_out",    "llm/errors",         "llm/tokens_in",   "llm/tokens_out"};
  return columns;
}

namespace {

// The counters in LlmColumns() order (also their checkpoint order); C may be const.
template <typename C>
auto Fields(C& c) {
  return std::array{&c.queries_offline, &c.queries_online, &c.completions, &c.cache_hits,
                    &c.screened_out,    &c.errors,         &c.tokens_in,   &c.tokens_out};
}

}  // namespace

void AppendLlmColumns(const llm::ClientCounters& c, std::vector<double>& extra) {
  for (const int64_t* v : Fields(c)) extra.push_back(static_cast<double>(*v));
}

void AddCounters(llm::ClientCounters& to, const llm::ClientCounters& from) {
  const auto src = Fields(from);
  const auto dst = Fields(to);
  for (size_t i = 0; i < dst.size(); ++i) *dst[i] += *src[i];
}

void SaveCounters(const llm::ClientCounters& c, core::BlobWriter& w) {
  for (const int64_t* v : Fields(c)) w.U64(static_cast<uint64_t>(*v));
}

llm::ClientCounters LoadCounters(core::BlobReader& in) {
  llm::ClientCounters c;
  for (int64_t* v : Fields(c)) *v = static_cast<int64_t>(in.U64());
  return c;
}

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

std::unique_ptr<env::MiniGridEnv> MakeSkillEnv(const Experiment& x, const std::string& method) {
  if (x.env.name == "frozenlake") {
    throw core::ConfigError("method '" + method +
                            "' executes MiniGrid skills; FrozenLake has none (env.name)");
  }
  return std::make_unique<env::MiniGridEnv>(x.env);
}

LevelPlanner::LevelPlanner(const Experiment& x, llm::Client& client)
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
