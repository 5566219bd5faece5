// The built-in simulated teacher (`llm.provider: simulated`). It is a simulation, not a
// language model: it reads the level (offline) or the agent's views (online) back out of the
// rendered prompt text alone, so it never knows more than a real LLM would be told, plans with
// search over what it read, and answers in the prompts' JSON format with synthetic token
// log-probabilities. Seeded and deterministic: the same prompt, profile and sample index give the
// same answer.
//
// Profiles reproduce the paper's observations as controlled experiments:
//   accurate_segmented  shortest plans, segments starting after the first pickup (the paper's
//                       best model: "from key pickup through the door, and from the door to the
//                       goal")
//   full                one shortest trajectory from the start
//   wasteful            like full, but looks back after every pickup (four wasted turns)
//   unreliable          like full, with a rate of wrong actions and hallucinated starts, its
//                       log-probabilities confident or not (`confident`)
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "mira/env/minigrid.h"
#include "mira/llm/provider.h"
#include "mira/skills/plan.h"

namespace mira::llm {

struct TeacherProfile {
  std::string name = "accurate_segmented";
  bool segmented = true;
  bool wasteful = false;
  double wrong_action_rate = 0.0;   // per action: replaced by another action
  double hallucination_rate = 0.0;  // per segment: its start moved to a wrong cell
  bool confident = true;            // errors carry high log-probabilities (else low)
  double latency_ms = 0.0;          // simulated wait per request (the wall-clock study)
  uint64_t seed = 0;
};

// The profile `name` with its defaults (unreliable: 0.2 wrong actions, 0.3 hallucinations);
// nullopt for an unknown name.
std::optional<TeacherProfile> MakeTeacherProfile(const std::string& name);
// "accurate_segmented, full, wasteful, unreliable".
std::string TeacherProfileNames();

// What the teacher reads from a level description (env::DescribeLevel text inside a prompt).
struct ParsedLevel {
  bool frozenlake = false;
  env::MiniGridState grid;            // MiniGrid levels
  std::vector<std::string> lake_map;  // FrozenLake rows
  int lake_state = 0;
};
// Parses the level description found anywhere in `prompt`; nullopt with `why` when it cannot.
std::optional<ParsedLevel> ParseLevelDescription(const std::string& prompt, std::string* why);

class SimulatedTeacher final : public Provider {
 public:
  explicit SimulatedTeacher(TeacherProfile profile) : profile_(std::move(profile)) {}
  std::string Name() const override { return "simulated"; }
  std::string Identity(const ChatRequest& request) const override;
  std::optional<ChatResponse> Complete(const ChatRequest& request, ProviderError* error) override;

  // The answer text for one prompt and sample index (no log-probs), for tests.
  std::string Answer(const std::string& prompt, int sample) const;

 private:
  std::string OfflineAnswer(const ParsedLevel& level, uint64_t seed) const;
  std::string OnlineAnswer(const std::string& prompt, uint64_t seed) const;
  // Plan prompts ({"plan": [...]}, LLM-RS, Sole-LLM, HRL options): the level's shortest plan in
  // skills (wasteful: a look at the door after each pickup; unreliable: at the wrong-action
  // rate, two steps swapped or an object's colour wrong).
  std::string PlanAnswer(const ParsedLevel& level, uint64_t seed) const;
  // Next-skill prompts ({"next": ...}, LLM4Teach): the skill that follows from what the agent has
  // seen and holds (unreliable: at the wrong-action rate, another plausible skill).
  std::string NextAnswer(const std::string& prompt, uint64_t seed) const;

  TeacherProfile profile_;
};

}  // namespace mira::llm
