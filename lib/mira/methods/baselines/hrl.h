// Hierarchical RL over LLM options (method hrl): the LLM's subgoal decompositions (offline
// prompts, cached) name the options, each executed by a skill on the agent's own view and what
// it has seen this episode; a PPO high-level policy picks an option whenever the previous one
// ended (semi-MDP: the option's rewards discounted within it, gamma^k over its k steps for the
// value that follows), with at most hrl.option_steps steps per option and, if configured, the
// primitive actions as one-step options. Frames count env steps, not decisions.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "mira/env/minigrid.h"
#include "mira/env/vec_env.h"
#include "mira/experiment/experiment.h"
#include "mira/llm/client.h"
#include "mira/rl/evaluate.h"
#include "mira/skills/skills.h"

namespace mira::methods {

// One option in progress in one env.
class OptionRunner {
 public:
  // `options` outlives the runner; actions >= options->size() are primitives.
  OptionRunner(const std::vector<skills::Skill>* options, int step_cap)
      : options_(options), step_cap_(step_cap) {}
  void Start(int action, const skills::WorldModel& world);
  // The next primitive action, or -1 when the option is over. An option that cannot act at
  // all (done or failed at once) takes one "done" step, so every decision lasts a step. An
  // option cut at the step cap counts as failed.
  int Next(const env::MiniGridEnv& env, const skills::WorldModel& world);
  bool Failed() const { return failed_; }

 private:
  const std::vector<skills::Skill>* options_;
  int step_cap_;
  int action_ = 0;
  int taken_ = 0;
  bool failed_ = false;
  skills::SkillRunner runner_;
};

// A VecEnv whose actions are options: one Step runs every env's chosen option to its end.
class OptionEnv final : public env::BatchEnv {
 public:
  OptionEnv(env::VecEnv& inner, std::vector<skills::Skill> options, bool primitives, int step_cap,
            double gamma);
  int NumEnvs() const override { return inner_.NumEnvs(); }
  int NumActions() const override { return num_actions_; }
  int ObsBytes() const override { return inner_.ObsBytes(); }
  void ResetAll() override;
  void Step(std::span<const int> actions) override;
  std::span<const uint8_t> Obs() const override { return inner_.Obs(); }
  std::span<const int> Directions() const override { return inner_.Directions(); }
  std::span<const double> Rewards() const override { return rewards_; }
  std::span<const env::EpisodeEnd> Ends() const override { return ends_; }
  std::span<const uint8_t> FinalObs(int i) const override { return inner_.FinalObs(i); }
  int FinalDirection(int i) const override { return inner_.FinalDirection(i); }
  std::span<const int> EpisodeLengths() const override { return decisions_; }
  std::span<const uint64_t> CurrentLevels() const override { return inner_.CurrentLevels(); }
  env::Env& At(int i) override { return inner_.At(i); }
  std::span<const int> StepFrames() const override { return frames_; }
  std::string SaveState() const override;
  void LoadState(std::string_view blob) override;

  const std::vector<skills::Skill>& Options() const { return options_; }
  // Decisions, their env steps and failed options since the last call.
  struct Counts {
    int64_t decisions = 0, frames = 0, failed = 0;
  };
  Counts TakeCounts() { return std::exchange(counts_, Counts{}); }

 private:
  env::VecEnv& inner_;
  std::vector<skills::Skill> options_;
  int num_actions_;
  int step_cap_;
  double gamma_;
  std::vector<skills::WorldModel> worlds_;
  std::vector<OptionRunner> runners_;
  std::vector<double> rewards_;
  std::vector<env::EpisodeEnd> ends_;
  std::vector<int> decisions_, frames_, primitive_;
  std::vector<double> discount_;  // per env, within the running option (scratch)
  std::vector<char> running_;
  Counts counts_;
};

// The options the LLM's offline answers name for `levels` (subgoals as skills, explore always
// first), sorted; asked through `client` with the offline template. A colour stays in an option
// only where it tells one level's subgoals apart (red and blue doors) or never changes (the
// red ball); where it changes with the level (DoorKey's key and door) it is left out.
std::vector<skills::Skill> OptionsFromLlm(const experiment::Experiment& x, llm::Client& client,
                                          const std::vector<uint64_t>& levels);

// Plays evaluation episodes of an hrl run's high-level network (its options in
// RUN/hrl/options.json).
std::vector<env::Episode> EvaluateHrl(const experiment::Experiment& x,
                                      const std::filesystem::path& run,
                                      const std::string& policy_blob,
                                      const std::vector<uint64_t>& levels,
                                      const rl::EvalOptions& options);

}  // namespace mira::methods
