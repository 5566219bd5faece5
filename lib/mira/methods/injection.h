// Soft logit injection (paper section 3.2): a screened "discourage" answer subtracts a bounded
// penalty from those actions' logits in every env, for at most `steps` steps or until that env's
// subgoal phase changes. The penalty is finite, so no action's probability reaches 0.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "mira/core/blob.h"
#include "mira/env/vec_env.h"
#include "mira/rl/ppo.h"

namespace mira::methods {

// The injection state of every env of a VecEnv, applied to the behaviour policy's logits.
class Injection final : public rl::ActionBias {
 public:
  // `envs` must outlive the injection; its subgoal stages decide when an injection ends.
  explicit Injection(env::VecEnv& envs);

  // Starts discouraging `actions` by `penalty` in every env for up to `steps` Bias calls each,
  // replacing any injection under way; each env remembers its subgoal stage now.
  void Start(const std::vector<int>& actions, double penalty, int steps);

  // Subtracts the penalty from env `env`'s discouraged logits while its injection lasts; ends it
  // (and changes nothing) once the env's subgoal stage differs from the one at Start.
  void Bias(int env, std::span<float> logits) override;

  // Env steps whose logits carried an injection since the last call.
  int64_t TakeBiasedSteps();

  // The per-env state for a checkpoint (the biased-step count is not part of it).
  void Save(core::BlobWriter& w) const;
  // Restores Save(); BlobReader::Fail (core::RuntimeError) for another number of envs.
  void Load(core::BlobReader& in);

 private:
  struct PerEnv {
    int remaining = 0;
    double penalty = 0.0;
    int stage = 0;
    uint32_t mask = 0;
  };
  env::VecEnv& envs_;
  std::vector<PerEnv> per_env_;
  int64_t biased_steps_ = 0;
};

}  // namespace mira::methods
