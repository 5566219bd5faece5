// LLM answers: the JSON extractor, the depth guard, the offline/online/plan/next answer parsers
// and what validates their content (offline segments replayed on a DoorKey-5x5 level, plans
// verified on one). The parsers never throw: an unusable answer is nullopt with a reason.
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "fuzz/fuzz_util.h"
#include "mira/core/json_depth.h"
#include "mira/env/minigrid.h"
#include "mira/llm/answer.h"
#include "mira/llm/offline.h"
#include "mira/skills/plan.h"

namespace {

using namespace mira;

// A property the parsers promise; a broken one is a bug.
void Require(bool ok) {
  if (!ok) std::abort();
}

env::EnvParams DoorKey5() {
  env::EnvParams p;
  p.name = "doorkey";
  p.size = 5;
  return p;
}

void CheckOffline(std::string_view text, const std::string& env_name) {
  std::string why;
  const auto a = llm::ParseOfflineAnswer(text, env_name, &why);
  if (!a) {
    Require(!why.empty());
    return;
  }
  Require(a->subgoals.size() <= llm::kMaxSubgoals);
  Require(!a->segments.empty() && a->segments.size() <= llm::kMaxSegments);
  for (const llm::AnswerSegment& s : a->segments) {
    Require(!s.actions.empty() && s.actions.size() <= llm::kMaxSegmentActions);
    Require(!s.subgoal.empty());
  }
  (void)llm::Canonical(*a);
  if (env_name != "doorkey") return;
  // The validator: every segment replayed on a level (a start it cannot have drops it; the
  // first impossible step cuts it).
  const env::EnvParams params = DoorKey5();
  for (const llm::AnswerSegment& s : a->segments) {
    int cut = 0;
    const auto steps = llm::ReplaySuggestion(params, 3, s.start, s.doors_given, s.actions, &cut);
    Require(steps.size() <= s.actions.size() && cut >= 0);
  }
}

void CheckOnline(std::string_view text, const std::string& env_name) {
  std::string why;
  const auto a = llm::ParseOnlineAnswer(text, env_name, &why);
  if (!a) {
    Require(!why.empty());
    return;
  }
  Require(!a->actions.empty() && a->actions.size() <= llm::kMaxSegmentActions);
  (void)llm::Canonical(*a);
}

void CheckPlan(std::string_view text) {
  std::string why;
  const auto plan = llm::ParsePlanAnswer(text, &why);
  if (!plan) {
    Require(!why.empty());
  } else {
    Require(!plan->empty() && plan->size() <= llm::kMaxSubgoals);
    (void)skills::PlanText(*plan);
    env::MiniGridEnv e(DoorKey5());
    e.Reset(3);
    const skills::Verdict v = skills::VerifyPlan(e, *plan, 50);
    Require(v.ok || !v.why.empty());
    (void)skills::Feedback(*plan, v);
  }
  why.clear();
  const auto next = llm::ParseNextAnswer(text, &why);
  if (!next) Require(!why.empty());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mira::fuzz::Quiet();
  const std::string text = mira::fuzz::Input(data, size);

  (void)core::JsonNestingDepth(text);
  if (const auto object = llm::ExtractJsonObject(text)) {
    // A piece of the text that parses, no deeper than the guard allows.
    Require(text.find(*object) != std::string::npos);
    Require(nlohmann::json::accept(*object));
    Require(core::JsonNestingDepth(*object) <= core::kMaxJsonDepth);
  }
  for (const std::string env_name : {"doorkey", "frozenlake"}) {
    CheckOffline(text, env_name);
    CheckOnline(text, env_name);
  }
  CheckPlan(text);
  (void)llm::ParseAction(text.substr(0, 64), "doorkey");
  (void)llm::ParseAction(text.substr(0, 64), "frozenlake");
  return 0;
}
