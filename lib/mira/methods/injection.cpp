#include "mira/methods/injection.h"

#include <utility>

#include "mira/env/subgoal.h"

namespace mira::methods {

Injection::Injection(env::VecEnv& envs) : envs_(envs), per_env_(envs.NumEnvs()) {}

void Injection::Start(const std::vector<int>& actions, double penalty, int steps) {
  for (int i = 0; i < envs_.NumEnvs(); ++i) {
    PerEnv& p = per_env_[i];
    p.remaining = steps;
    p.penalty = penalty;
    p.stage = env::CurrentSubgoal(envs_.At(i)).stage;
    p.mask = 0;
    for (int a : actions) p.mask |= 1u << a;
  }
}

void Injection::Bias(int env, std::span<float> logits) {
  PerEnv& p = per_env_[env];
  if (p.remaining <= 0) return;
  if (env::CurrentSubgoal(envs_.At(env)).stage != p.stage) {
    p.remaining = 0;  // the task segment it was about is over
    return;
  }
  for (size_t a = 0; a < logits.size(); ++a) {
    if (p.mask & (1u << a)) logits[a] -= static_cast<float>(p.penalty);
  }
  --p.remaining;
  ++biased_steps_;
}

int64_t Injection::TakeBiasedSteps() { return std::exchange(biased_steps_, 0); }

void Injection::Save(core::BlobWriter& w) const {
  w.U32(static_cast<uint32_t>(per_env_.size()));
  for (const PerEnv& p : per_env_) {
    w.I32(p.remaining);
    w.F64(p.penalty);
    w.I32(p.stage);
    w.U32(p.mask);
  }
}

void Injection::Load(core::BlobReader& in) {
  if (in.U32() != per_env_.size()) in.Fail("injection state for another number of envs");
  for (PerEnv& p : per_env_) {
    p.remaining = in.I32();
    p.penalty = in.F64();
    p.stage = in.I32();
    p.mask = in.U32();
  }
}

}  // namespace mira::methods
