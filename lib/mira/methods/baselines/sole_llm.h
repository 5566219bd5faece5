// The Sole-LLM baseline's player (method sole_llm, and `mira eval` of a sole_llm run): the LLM's
// plan per level executed by the skills under full observability, replanning on failure.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <vector>

#include "mira/core/blob.h"
#include "mira/env/minigrid.h"
#include "mira/experiment/experiment.h"
#include "mira/llm/client.h"
#include "mira/methods/baselines/level_planner.h"
#include "mira/rl/evaluate.h"
#include "mira/skills/plan.h"

namespace mira::methods {

class SoleLlmPlayer {
 public:
  SoleLlmPlayer(const experiment::Experiment& x, llm::Client& client, int num_envs);
  // Env `i` starts an episode of `level` (in `e`, at its start).
  void StartEpisode(int i, uint64_t level, const env::MiniGridEnv& e);
  // The action env `i` takes in state `e`.
  int Act(int i, const env::MiniGridEnv& e);
  size_t LevelsPlanned() const { return plans_.size(); }
  int64_t Replans() const { return replans_; }
  void Save(core::BlobWriter& w) const;
  void Load(core::BlobReader& in);

 private:
  struct PerEnv {
    skills::WorldModel world;
    skills::PlanExecutor executor;
    int replans = 0;
    bool waiting = false;  // no replans left: "done" until the episode ends
  };
  // The plan of `level` from its start, asked the first time (empty when screened out).
  const skills::Plan& LevelPlan(uint64_t level);

  std::unique_ptr<env::MiniGridEnv> probe_;
  LevelPlanner planner_;
  int step_cap_;
  int max_replans_;
  std::map<uint64_t, skills::Plan> plans_;
  std::vector<PerEnv> per_env_;
  int64_t replans_ = 0;
};

// Plays `episodes` episodes on `levels` (in order, cycling) with the Sole-LLM player, asking
// through the experiment's LLM client (and cache); requests are logged to `call_log` if set.
std::vector<env::Episode> EvaluateSoleLlm(const experiment::Experiment& x,
                                          const std::vector<uint64_t>& levels, int episodes,
                                          const std::filesystem::path& call_log);

}  // namespace mira::methods
