// N environments stepped as one batch, with automatic reset onto training levels.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mira/core/rng.h"
#include "mira/env/env.h"
#include "mira/env/episode.h"

namespace mira::env {

// What finished in the last Step for one env (valid when finished is true).
struct EpisodeEnd {
  bool finished = false;
  bool terminated = false;
  bool truncated = false;
  double episode_return = 0.0;  // the environment's own return
  int length = 0;
  uint64_t level_seed = 0;

  // The finished episode as env slot `env_index` played it.
  Episode Record(int env_index) const {
    return {env_index, level_seed, episode_return, length, terminated, truncated};
  }
};

// Everything needed to put a VecEnv back where it was: per env, the level it plays and the
// actions taken since that level was reset (replayed on restore: Reset is deterministic), the
// running episode's return and length, and each env's level-choice stream.
struct VecEnvState {
  struct PerEnv {
    uint64_t level = 0;
    uint64_t episode_index = 0;  // the env's EpisodeIndex() when that level was reset
    std::vector<uint8_t> actions;
    double episode_return = 0.0;
    int length = 0;
    core::Rng::State level_rng{};
  };
  std::vector<PerEnv> envs;

  // As a binary blob, and back (throws core::RuntimeError on a corrupt blob).
  std::string Serialize() const;
  static VecEnvState Parse(std::string_view blob);
};

// N environments stepped together, as PPO collects from them: a VecEnv, or a wrapper whose
// actions are options lasting several env steps (HRL).
class BatchEnv {
 public:
  virtual ~BatchEnv() = default;
  virtual int NumEnvs() const = 0;
  virtual int NumActions() const = 0;
  virtual int ObsBytes() const = 0;
  // Starts a fresh episode in every env.
  virtual void ResetAll() = 0;
  // One step (one decision) of every env with actions[i]; a negative action leaves that env as
  // it is. Fills rewards, ends and observations; a finished env is reset onto its next level.
  virtual void Step(std::span<const int> actions) = 0;
  // Observations of all envs, NumEnvs() * ObsBytes() bytes, env-major.
  virtual std::span<const uint8_t> Obs() const = 0;
  virtual std::span<const int> Directions() const = 0;
  virtual std::span<const double> Rewards() const = 0;
  virtual std::span<const EpisodeEnd> Ends() const = 0;
  // The last observation of the episode env `i` finished in the last Step (valid when
  // Ends()[i].finished): what a truncated episode's value bootstraps from.
  virtual std::span<const uint8_t> FinalObs(int i) const = 0;
  virtual int FinalDirection(int i) const = 0;
  // Steps (decisions) each env has taken in the episode it is playing now.
  virtual std::span<const int> EpisodeLengths() const = 0;
  // The level seed each env is playing now.
  virtual std::span<const uint64_t> CurrentLevels() const = 0;
  virtual Env& At(int i) = 0;
  // Environment steps each env's last Step took (all 1 when empty): an option's duration k,
  // over which PPO discounts by gamma^k (semi-MDP).
  virtual std::span<const int> StepFrames() const { return {}; }
  // Everything to continue exactly, as a blob, and back (throws core::RuntimeError).
  virtual std::string SaveState() const = 0;
  virtual void LoadState(std::string_view blob) = 0;
};

// Steps N envs; an env whose episode ends is reset onto a level drawn uniformly from `levels`
// (its own stream), so its observation is then the new episode's first one. Env i's stochastic
// dynamics use stream DeriveSeed(seed, "vec_env.dynamics", i). Stepping is single-threaded:
// at ~100 ns a step, a thread hand-off would cost more than it saves; the network is what
// runs on several threads.
class VecEnv final : public BatchEnv {
 public:
  // `seed` derives one level-choice stream per env index.
  VecEnv(const EnvParams& params, ObsMode mode, int num_envs, std::vector<uint64_t> levels,
         uint64_t seed);

  int NumEnvs() const override { return static_cast<int>(envs_.size()); }
  int NumActions() const override;
  ObsMode Mode() const { return mode_; }
  int ObsBytes() const override { return obs_bytes_; }

  // Starts a fresh episode in every env.
  void ResetAll() override;
  // One step of every env with actions[i]; fills rewards, ends and observations. An env whose
  // action is negative is left as it is this step (reward 0, no end).
  void Step(std::span<const int> actions) override;

  // The state to checkpoint, and its restoration (same params and env count, else MIRA_CHECK).
  VecEnvState GetState() const;
  void SetState(const VecEnvState& state);
  std::string SaveState() const override { return GetState().Serialize(); }
  // Throws core::RuntimeError for a corrupt blob or one saved with another number of envs.
  void LoadState(std::string_view blob) override;

  std::span<const uint8_t> Obs() const override { return obs_; }
  std::span<const int> Directions() const override { return directions_; }
  std::span<const double> Rewards() const override { return rewards_; }
  std::span<const EpisodeEnd> Ends() const override { return ends_; }
  std::span<const uint8_t> FinalObs(int i) const override {
    return std::span<const uint8_t>(final_obs_)
        .subspan(static_cast<size_t>(i) * obs_bytes_, obs_bytes_);
  }
  int FinalDirection(int i) const override { return final_directions_[i]; }
  std::span<const int> EpisodeLengths() const override { return lengths_; }
  std::span<const uint64_t> CurrentLevels() const override { return current_levels_; }
  Env& At(int i) override { return *envs_[i]; }
  // Called with each env whose episode just ended, in its last state, before it is reset
  // (e.g. for a potential of the final state); empty = none.
  void SetEpisodeEndHook(std::function<void(int, const Env&)> hook) { end_hook_ = std::move(hook); }

 private:
  void ResetOne(int i);

  ObsMode mode_;
  int obs_bytes_;
  std::vector<uint64_t> levels_;
  std::vector<std::unique_ptr<Env>> envs_;
  std::vector<core::Rng> level_rngs_;
  std::vector<uint8_t> obs_;
  std::vector<uint8_t> final_obs_;
  std::vector<int> final_directions_;
  std::vector<int> directions_;
  std::vector<double> rewards_;
  std::vector<EpisodeEnd> ends_;
  std::vector<uint64_t> current_levels_;
  std::vector<double> returns_;
  std::vector<int> lengths_;
  std::vector<std::vector<uint8_t>> histories_;  // actions since each env's last reset
  std::vector<uint64_t> reset_indices_;          // each env's EpisodeIndex() at that reset
  std::function<void(int, const Env&)> end_hook_;
};

}  // namespace mira::env
