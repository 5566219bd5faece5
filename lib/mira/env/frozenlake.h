// Gymnasium's FrozenLake-v1 (the standard 4x4 and 8x8 maps), with its exact transition table.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "mira/core/rng.h"
#include "mira/env/env.h"

namespace mira::env {

// FrozenLake's actions.
enum FrozenLakeAction : int { kLakeLeft = 0, kLakeDown = 1, kLakeRight = 2, kLakeUp = 3 };
inline constexpr int kNumFrozenLakeActions = 4;
inline constexpr int kMaxLakeSide = 8;

// One entry of Gymnasium's P[state][action]: (probability, next state, reward, terminated).
struct FrozenLakeOutcome {
  double prob = 0.0;
  int next_state = 0;
  double reward = 0.0;
  bool terminated = false;
  bool operator==(const FrozenLakeOutcome&) const = default;
};

// The map rows (top first) of the standard `side` x `side` map (side 4 or 8).
std::span<const char* const> FrozenLakeMap(int side);

// FrozenLake on a fixed map. The level seed does not change the map; it seeds the slips.
// Determinism: the slip stream of an episode is derived from (level seed, episode index,
// dynamics stream), where the episode index counts this env's resets (part of the state: Clone
// copies it, SetEpisodeIndex sets it) and the dynamics stream (default 0) tells envs of one
// batch apart. So a fresh env replays the same episodes for the same sequence of Reset seeds
// and actions, while repeated episodes on one level seed still see fresh slips (a small
// training pool of level seeds does not freeze the noise).
class FrozenLakeEnv final : public Env {
 public:
  // Makes the env for `params` (resolved here), on level seed 0 until the first Reset.
  explicit FrozenLakeEnv(const EnvParams& params);

  // The Env interface (env.h).
  const EnvParams& Params() const override { return params_; }
  int NumActions() const override { return kNumFrozenLakeActions; }
  void Reset(uint64_t level_seed) override;
  StepResult Step(int action) override;
  bool Done() const override { return done_; }
  // Only ObsMode::kIndex: one byte, the state index row * side + col.
  void WriteObs(ObsMode mode, uint8_t* out) const override;
  int Direction() const override { return 0; }
  int StepCount() const override { return step_count_; }
  int MaxSteps() const override { return params_.max_steps; }
  const std::string& Mission() const override { return mission_; }
  // The map letters (S F H G), 3 characters per cell, the agent's cell in brackets: "[S]".
  std::string Ascii() const override;
  std::unique_ptr<Env> Clone() const override;
  SymbolicState Symbolic() const override;
  // Any frozen cell (or the start); never a hole or the goal, where no step starts.
  std::string PlaceAgent(const SymbolicState& s) override;
  void SetDynamicsStream(uint64_t stream) override { dynamics_stream_ = stream; }

  // Map side (4 or 8), number of states (side^2) and the agent's state (row * side + col).
  int Side() const { return side_; }
  int NumStates() const { return side_ * side_; }
  int State() const { return state_; }
  // The map letter ('S', 'F', 'H' or 'G') of a state.
  char Letter(int state) const { return map_[state / side_][state % side_]; }
  // Gymnasium's info["prob"] of the last transition (1 after Reset).
  double LastProb() const { return last_prob_; }
  // Gymnasium's P[state][action], entries in its order.
  std::span<const FrozenLakeOutcome> Transitions(int state, int action) const;
  // Puts the agent on `state` after `step_count` steps of a running episode (golden replay);
  // the episode is over when that state is a hole or the goal or the step limit is reached.
  void SetState(int state, int step_count);
  // The episode index the next Reset uses (it seeds the slips with the level seed).
  uint64_t EpisodeIndex() const override { return episode_index_; }
  // Sets the episode index the next Reset uses.
  void SetEpisodeIndex(uint64_t index) override { episode_index_ = index; }

 private:
  static constexpr int kMaxStates = kMaxLakeSide * kMaxLakeSide;

  EnvParams params_;
  int side_ = 0;
  std::span<const char* const> map_;
  std::array<std::array<std::array<FrozenLakeOutcome, 3>, kNumFrozenLakeActions>, kMaxStates>
      table_{};
  std::array<std::array<uint8_t, kNumFrozenLakeActions>, kMaxStates> num_outcomes_{};
  int state_ = 0;
  int step_count_ = 0;
  bool done_ = false;
  double last_prob_ = 1.0;
  uint64_t episode_index_ = 0;
  uint64_t dynamics_stream_ = 0;
  core::Rng rng_;
  std::string mission_;  // FrozenLake has none
};

}  // namespace mira::env
