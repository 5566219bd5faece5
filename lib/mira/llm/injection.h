// Soft logit injection (paper section 3.2): a screened "discourage" answer subtracts a bounded
// penalty from those actions' logits "until the current task segment is completed". The penalty
// is finite, so no action's probability reaches 0.
//
// Two scopes:
//  kSituation  the answer is about the situation it was asked from (a level and a plan stage,
//              from that episode's views): it biases every env playing that level while it is
//              in that stage, each time it gets there, until the env completes the stage; the
//              penalty decays with its own half-life (in frames) and the rule ends when it has
//              faded. With `in_loss` the update adds the same bias to the learner's logits
//              (rl::ActionBias::InLoss), so PPO's ratios and KL term do not distil it into the
//              network: it guides acting while it lasts and leaves no trace after.
//  kAllEnvs    the earlier behaviour: every env, from the moment of the answer, for at most
//              `max_steps` steps or until that env's stage changes.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "mira/core/blob.h"
#include "mira/env/vec_env.h"
#include "mira/rl/ppo.h"

namespace mira::llm {

struct InjectionOptions {
  enum class Scope { kSituation, kAllEnvs };
  Scope scope = Scope::kSituation;
  bool in_loss = true;  // add the bias in the PPO loss as well (kSituation's default)
  int max_steps =
      0;  // steps per env and stage visit it may bias (kAllEnvs: per answer); 0 = no cap
  double half_life = 0.0;  // kSituation: frames over which the penalty halves; 0 = no decay
};

// The injection state of every env of a VecEnv, applied to the behaviour policy's logits.
class Injection final : public rl::ActionBias {
 public:
  // `envs` must outlive the injection; its levels and subgoal stages decide where it acts.
  Injection(env::VecEnv& envs, const InjectionOptions& options);

  // An answer asked from plan stage `stage` of `level`: discourage `actions` by `penalty`.
  // kSituation adds a rule for (level, stage), replacing one there; kAllEnvs starts in every env
  // at once (each remembering its stage now), replacing any injection under way.
  void Start(uint64_t level, int stage, const std::vector<int>& actions, double penalty);

  // Subtracts the penalties that apply to env `env` now from its discouraged logits.
  void Bias(int env, std::span<float> logits) override;
  bool InLoss() const override { return options_.in_loss; }
  InjectionOptions::Scope Scope() const { return options_.scope; }

  // `frames` more frames were played: kSituation's penalties decay; faded rules end.
  void Advance(int64_t frames);

  // Env steps whose logits carried an injection since the last call.
  int64_t TakeBiasedSteps();
  // Rules in force (kSituation) or envs with an injection under way (kAllEnvs).
  int Active() const;

  // The state for a checkpoint (the biased-step count is not part of it).
  void Save(core::BlobWriter& w) const;
  // Restores Save(); BlobReader::Fail (core::RuntimeError) for another number of envs.
  void Load(core::BlobReader& in);

 private:
  struct Rule {
    uint64_t level = 0;
    int stage = 0;
    uint32_t mask = 0;
    double penalty = 0.0;  // now (after decay)
    double initial = 0.0;
  };
  struct PerEnv {
    int remaining = 0;  // kAllEnvs: steps left; kSituation: steps biased in this stage visit
    double penalty = 0.0;
    int stage = 0;
    uint64_t level = 0;
    uint32_t mask = 0;
    int last_step = 0;  // kSituation: the env's episode step at the last Bias call
  };
  env::VecEnv& envs_;
  InjectionOptions options_;
  std::vector<Rule> rules_;
  std::vector<PerEnv> per_env_;
  int64_t biased_steps_ = 0;
};

}  // namespace mira::llm
