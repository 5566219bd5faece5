#include "mira/env/vec_env.h"

#include "mira/core/check.h"

namespace mira::env {

VecEnv::VecEnv(const EnvParams& params, ObsMode mode, int num_envs, std::vector<uint64_t> levels,
               uint64_t seed)
    : mode_(mode), obs_bytes_(ObsSize(mode)), levels_(std::move(levels)) {
  MIRA_CHECK(num_envs > 0, "a VecEnv needs at least one env");
  MIRA_CHECK(!levels_.empty(), "a VecEnv needs at least one level seed");
  const EnvParams resolved = ResolveParams(params);
  envs_.reserve(num_envs);
  for (int i = 0; i < num_envs; ++i) {
    envs_.push_back(MakeEnv(resolved));
    level_rngs_.emplace_back(core::DeriveSeed(seed, "vec_env.levels", i));
  }
  obs_.assign(static_cast<size_t>(num_envs) * obs_bytes_, 0);
  final_obs_.assign(static_cast<size_t>(num_envs) * obs_bytes_, 0);
  final_directions_.assign(num_envs, 0);
  directions_.assign(num_envs, 0);
  rewards_.assign(num_envs, 0.0);
  ends_.assign(num_envs, EpisodeEnd{});
  current_levels_.assign(num_envs, 0);
  returns_.assign(num_envs, 0.0);
  lengths_.assign(num_envs, 0);
}

int VecEnv::NumActions() const { return envs_.front()->NumActions(); }

void VecEnv::ResetOne(int i) {
  const auto pick = level_rngs_[i].UniformInt(0, static_cast<int64_t>(levels_.size()));
  current_levels_[i] = levels_[pick];
  envs_[i]->Reset(current_levels_[i]);
  returns_[i] = 0.0;
  lengths_[i] = 0;
  envs_[i]->WriteObs(mode_, obs_.data() + static_cast<size_t>(i) * obs_bytes_);
  directions_[i] = envs_[i]->Direction();
}

void VecEnv::ResetAll() {
  for (int i = 0; i < NumEnvs(); ++i) {
    ResetOne(i);
    rewards_[i] = 0.0;
    ends_[i] = EpisodeEnd{};
  }
}

void VecEnv::Step(std::span<const int> actions) {
  MIRA_CHECK(static_cast<int>(actions.size()) == NumEnvs(), "one action per env");
  for (int i = 0; i < NumEnvs(); ++i) {
    Env& env = *envs_[i];
    const StepResult r = env.Step(actions[i]);
    rewards_[i] = r.reward;
    returns_[i] += r.reward;
    lengths_[i] += 1;
    EpisodeEnd& end = ends_[i];
    end = EpisodeEnd{};
    if (r.terminated || r.truncated) {
      end.finished = true;
      end.terminated = r.terminated;
      end.truncated = r.truncated;
      end.episode_return = returns_[i];
      end.length = lengths_[i];
      end.level_seed = current_levels_[i];
      env.WriteObs(mode_, final_obs_.data() + static_cast<size_t>(i) * obs_bytes_);
      final_directions_[i] = env.Direction();
      ResetOne(i);
    } else {
      env.WriteObs(mode_, obs_.data() + static_cast<size_t>(i) * obs_bytes_);
      directions_[i] = env.Direction();
    }
  }
}

}  // namespace mira::env
