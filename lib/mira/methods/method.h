// A training method as `mira train` drives it: one iteration at a time, with a state to
// checkpoint. MIRA and every baseline are Methods.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "mira/methods/experiment.h"
#include "mira/nn/actor_critic.h"

namespace mira::methods {

struct IterationStats;

// One finished episode, as episodes.csv records it.
struct EpisodeRecord {
  int env_index = 0;
  uint64_t level = 0;
  double episode_return = 0.0;  // the environment's own return
  int length = 0;
  bool success = false;  // terminated with a positive reward
  bool terminated = false;
  bool truncated = false;
};

class Method {
 public:
  virtual ~Method() = default;
  // Collects one iteration's batch (train.batch_size steps) and learns from it where the method
  // learns; appends the episodes that ended and fills the train/* fields it has. Returns the
  // environment steps taken.
  virtual int64_t Iterate(std::vector<EpisodeRecord>& finished, IterationStats& stats) = 0;
  // Everything needed to continue exactly, as a binary blob.
  virtual std::string SaveState() const = 0;
  // Restores SaveState(); throws core::RuntimeError when the blob does not fit this method.
  virtual void LoadState(std::string_view blob) = 0;
  // The policy network, for evaluation and the "best" checkpoint (nullptr when there is none).
  virtual const nn::ActorCritic* Policy() const { return nullptr; }
  // progress.csv columns of this method beyond the common ones (e.g. shaping/xi); Iterate
  // fills IterationStats::extra with one value per column, in this order.
  virtual std::vector<std::string> ExtraColumns() const { return {}; }
  // Called once before the first iteration of this process, with the run folder; `resumed`
  // when LoadState restored a checkpoint. Methods that ask an LLM before training (MIRA's
  // offline prior) do it here, logging to the run folder.
  virtual void Begin(const std::filesystem::path& /*run_dir*/, bool /*resumed*/) {}
  // Called after every iteration's row is written, with the run folder; `final` on the last
  // one. Methods with files of their own (MIRA's graph snapshots in memory/) write them here.
  virtual void AfterIteration(const IterationStats& /*stats*/,
                              const std::filesystem::path& /*run_dir*/, bool /*final*/) {}
};

// The method `experiment.method` names.
std::unique_ptr<Method> MakeMethod(const Experiment& experiment);

// The actor-critic the experiment's `model.*` keys and observation mode describe.
nn::ActorCriticSpec ModelSpec(const Experiment& experiment);

}  // namespace mira::methods
