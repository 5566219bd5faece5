// LLM answers: the JSON object pulled out of free text (code fences, prose), validated and
// normalised (action names and synonyms). An unusable answer is an expected event: the parsers
// return nullopt with the reason, never throw, and the answer fails screening.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mira/env/env.h"
#include "mira/skills/plan.h"

namespace mira::llm {

// Bounds on what an answer may hold (an answer beyond them is refused, not truncated).
inline constexpr size_t kMaxAnswerBytes = 64 * 1024;
inline constexpr size_t kMaxSubgoals = 32;
inline constexpr size_t kMaxSegments = 32;
inline constexpr size_t kMaxSegmentActions = 256;

// One trajectory segment of an offline answer.
struct AnswerSegment {
  std::string subgoal;       // what it completes
  env::SymbolicState start;  // x, y, dir (0 for FrozenLake), carried object; doors: the level's
  bool doors_given = false;  // `start.door_states` came from the answer
  std::vector<int> actions;
};

// The offline answer: subgoals in order and segments.
struct OfflineAnswer {
  std::vector<std::string> subgoals;
  std::vector<AnswerSegment> segments;
};

// The online answer: a short plan from the agent's pose, or actions to discourage.
struct OnlineAnswer {
  enum class Kind { kPlan, kDiscourage };
  Kind kind = Kind::kPlan;
  std::string subgoal;  // plans: what the plan achieves
  std::vector<int> actions;
};

// The first complete JSON object in `text` that parses, as text; nullopt when there is none.
std::optional<std::string> ExtractJsonObject(std::string_view text);

// An action of `env` by name, with synonyms ("turn left", "move forward", "open", "pick up",
// "grab", "go down", ...; FrozenLake also "0".."3"); -1 when unknown.
int ParseAction(const std::string& name, const std::string& env);

// Parses an offline answer for `env`; on failure returns nullopt and sets `why`.
std::optional<OfflineAnswer> ParseOfflineAnswer(std::string_view text, const std::string& env,
                                                std::string* why);
// Parses an online answer for `env`; on failure returns nullopt and sets `why`.
std::optional<OnlineAnswer> ParseOnlineAnswer(std::string_view text, const std::string& env,
                                              std::string* why);

// Parses a plan answer ({"plan": ["<skill>", ...]}, skills in words, at most kMaxSubgoals);
// on failure returns nullopt and sets `why`.
std::optional<skills::Plan> ParsePlanAnswer(std::string_view text, std::string* why);
// Parses a next-skill answer ({"next": "<skill>"}); on failure returns nullopt and sets `why`.
std::optional<skills::Skill> ParseNextAnswer(std::string_view text, std::string* why);

// Canonical forms, equal for answers that mean the same (k-sample agreement): subgoals by their
// token sets, segments by start and actions.
std::string Canonical(const OfflineAnswer& a);
std::string Canonical(const OnlineAnswer& a);

}  // namespace mira::llm
