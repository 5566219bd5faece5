// LLM-RS's potential-based reward shaping (method llm_rs, llm_rs.cpp): per env, the progress
// along its level's plan; PPO learns from r + coef * (γ Φ(s') − Φ(s)), Φ = share of the plan's
// steps done in order, Φ = 0 at terminal states (a truncated episode's last state keeps its Φ).
// Over an episode of T steps, Σ_t γ^t F_t = γ^T Φ(s_T) − Φ(s_0).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "mira/core/blob.h"
#include "mira/env/minigrid.h"
#include "mira/env/vec_env.h"
#include "mira/rl/ppo.h"
#include "mira/skills/plan.h"

namespace mira::methods {

// Shapes the rewards of `envs` (MiniGrid envs); registers the VecEnv episode-end hook.
class PotentialShaper final : public rl::RewardShaper {
 public:
  // The plan of a level (asked the first time).
  using PlanFor = std::function<const skills::Plan&(uint64_t level)>;

  PotentialShaper(env::VecEnv& envs, double gamma, double coef, PlanFor plan_for)
      : envs_(envs),
        gamma_(gamma),
        coef_(coef),
        plan_for_(std::move(plan_for)),
        per_env_(envs.NumEnvs()) {
    envs_.SetEpisodeEndHook([this](int i, const env::Env& e) {
      // A truncated episode bootstraps from its last state: its potential counts.
      PerEnv& p = per_env_[i];
      p.progress.Update(static_cast<const env::MiniGridEnv&>(e));
      p.phi_final = p.progress.Potential();
    });
  }
  ~PotentialShaper() override { envs_.SetEpisodeEndHook({}); }

  // Starts every env's current episode (a fresh run).
  void StartAll() {
    for (int i = 0; i < envs_.NumEnvs(); ++i) StartEpisode(i);
  }

  float Shape(int i, float reward, const env::EpisodeEnd& end) override {
    PerEnv& p = per_env_[i];
    double phi_next = 0.0;
    if (!end.finished) {
      p.progress.Update(Env(i));
      phi_next = p.progress.Potential();
    } else if (!end.terminated) {
      phi_next = p.phi_final;
    }
    const double f = gamma_ * phi_next - p.phi;
    p.phi = phi_next;
    sum_f_ += f;
    ++steps_;
    if (end.finished) StartEpisode(i);
    return static_cast<float>(reward + coef_ * f);
  }

  double TakeMeanShaping() {
    const double mean = steps_ > 0 ? sum_f_ / static_cast<double>(steps_) : 0.0;
    sum_f_ = 0.0;
    steps_ = 0;
    return mean;
  }

  void Save(core::BlobWriter& w) const {
    w.U32(static_cast<uint32_t>(per_env_.size()));
    for (const PerEnv& p : per_env_) {
      w.U64(p.level);
      w.I32(p.progress.Done());
      w.F64(p.phi);
    }
  }

  void Load(core::BlobReader& in) {
    if (in.U32() != per_env_.size()) in.Fail("LLM-RS state for another number of envs");
    for (int i = 0; i < static_cast<int>(per_env_.size()); ++i) {
      PerEnv& p = per_env_[i];
      p.level = in.U64();
      const int done = in.I32();
      p.phi = in.F64();
      const skills::Plan& plan = plan_for_(p.level);
      if (done < 0 || done > static_cast<int>(plan.size())) in.Fail("plan progress out of range");
      p.progress.Start(&plan, done);
    }
  }

 private:
  struct PerEnv {
    uint64_t level = 0;
    skills::PlanProgress progress;
    double phi = 0.0;        // Φ of the state the env is in
    double phi_final = 0.0;  // Φ of the last state of the episode that just ended
  };

  const env::MiniGridEnv& Env(int i) const {
    return static_cast<const env::MiniGridEnv&>(envs_.At(i));
  }

  void StartEpisode(int i) {
    PerEnv& p = per_env_[i];
    p.level = envs_.CurrentLevels()[i];
    p.progress.Start(&plan_for_(p.level));
    p.progress.Update(Env(i));
    p.phi = p.progress.Potential();
  }

  env::VecEnv& envs_;
  double gamma_;
  double coef_;
  PlanFor plan_for_;
  std::vector<PerEnv> per_env_;
  double sum_f_ = 0.0;
  int64_t steps_ = 0;
};

}  // namespace mira::methods
