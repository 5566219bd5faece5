#include "mira/llm/injection.h"

#include <cmath>
#include <utility>

#include "mira/env/subgoal.h"

namespace mira::llm {
namespace {

uint32_t MaskOf(const std::vector<int>& actions) {
  uint32_t mask = 0;
  for (int a : actions) mask |= 1u << a;
  return mask;
}

void Subtract(std::span<float> logits, uint32_t mask, double penalty) {
  for (size_t a = 0; a < logits.size(); ++a) {
    if (mask & (1u << a)) logits[a] -= static_cast<float>(penalty);
  }
}

// A rule has faded once its penalty is below this share of where it started.
constexpr double kFaded = 1e-3;

}  // namespace

Injection::Injection(env::VecEnv& envs, const InjectionOptions& options)
    : envs_(envs), options_(options), per_env_(envs.NumEnvs()) {}

void Injection::Start(uint64_t level, int stage, const std::vector<int>& actions, double penalty) {
  const uint32_t mask = MaskOf(actions);
  if (options_.scope == InjectionOptions::Scope::kSituation) {
    std::erase_if(rules_, [&](const Rule& r) { return r.level == level && r.stage == stage; });
    rules_.push_back({level, stage, mask, penalty, penalty});
    return;
  }
  for (int i = 0; i < envs_.NumEnvs(); ++i) {
    PerEnv& p = per_env_[i];
    p.remaining = options_.max_steps > 0 ? options_.max_steps : 1 << 30;
    p.penalty = penalty;
    p.stage = env::CurrentSubgoal(envs_.At(i)).stage;
    p.mask = mask;
  }
}

void Injection::Bias(int env, std::span<float> logits) {
  PerEnv& p = per_env_[env];
  if (options_.scope == InjectionOptions::Scope::kAllEnvs) {
    if (p.remaining <= 0) return;
    if (env::CurrentSubgoal(envs_.At(env)).stage != p.stage) {
      p.remaining = 0;  // the task segment it was about is over
      return;
    }
    Subtract(logits, p.mask, p.penalty);
    --p.remaining;
    ++biased_steps_;
    return;
  }
  if (rules_.empty()) return;
  const uint64_t level = envs_.CurrentLevels()[env];
  const int stage = env::CurrentSubgoal(envs_.At(env)).stage;
  const int step = envs_.EpisodeLengths()[env];
  if (level != p.level || stage != p.stage || step < p.last_step) {
    // A new stage visit (or the same stage in a new episode): its step count starts again.
    p.level = level;
    p.stage = stage;
    p.remaining = 0;
  }
  p.last_step = step;
  if (options_.max_steps > 0 && p.remaining >= options_.max_steps) return;
  bool biased = false;
  for (const Rule& r : rules_) {
    if (r.level != level || r.stage != stage) continue;
    Subtract(logits, r.mask, r.penalty);
    biased = true;
  }
  if (biased) {
    ++p.remaining;
    ++biased_steps_;
  }
}

void Injection::Advance(int64_t frames) {
  if (options_.scope != InjectionOptions::Scope::kSituation || options_.half_life <= 0.0) return;
  const double factor = std::exp2(-static_cast<double>(frames) / options_.half_life);
  for (Rule& r : rules_) r.penalty *= factor;
  std::erase_if(rules_, [](const Rule& r) { return r.penalty < kFaded * r.initial; });
}

int64_t Injection::TakeBiasedSteps() { return std::exchange(biased_steps_, 0); }

int Injection::Active() const {
  if (options_.scope == InjectionOptions::Scope::kSituation) return static_cast<int>(rules_.size());
  int n = 0;
  for (const PerEnv& p : per_env_) n += p.remaining > 0 ? 1 : 0;
  return n;
}

void Injection::Save(core::BlobWriter& w) const {
  w.U32(static_cast<uint32_t>(per_env_.size()));
  for (const PerEnv& p : per_env_) {
    w.I32(p.remaining);
    w.F64(p.penalty);
    w.I32(p.stage);
    w.U32(p.mask);
    w.U64(p.level);
    w.I32(p.last_step);
  }
  w.U32(static_cast<uint32_t>(rules_.size()));
  for (const Rule& r : rules_) {
    w.U64(r.level);
    w.I32(r.stage);
    w.U32(r.mask);
    w.F64(r.penalty);
    w.F64(r.initial);
  }
}

void Injection::Load(core::BlobReader& in) {
  if (in.U32() != per_env_.size()) in.Fail("injection state for another number of envs");
  for (PerEnv& p : per_env_) {
    p.remaining = in.I32();
    p.penalty = in.F64();
    p.stage = in.I32();
    p.mask = in.U32();
    p.level = in.U64();
    p.last_step = in.I32();
  }
  const uint32_t n = in.U32();
  if (n > 1'000'000) in.Fail("implausible number of injection rules");
  rules_.clear();
  for (uint32_t k = 0; k < n; ++k) {
    Rule r;
    r.level = in.U64();
    r.stage = in.I32();
    r.mask = in.U32();
    r.penalty = in.F64();
    r.initial = in.F64();
    rules_.push_back(r);
  }
}

}  // namespace mira::llm
