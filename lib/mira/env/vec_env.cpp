#include "mira/env/vec_env.h"

#include "mira/core/blob.h"
#include "mira/core/check.h"
#include "mira/core/error.h"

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
    envs_.back()->SetDynamicsStream(core::DeriveSeed(seed, "vec_env.dynamics", i));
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
  histories_.resize(num_envs);
  reset_indices_.assign(num_envs, 0);
}

int VecEnv::NumActions() const { return envs_.front()->NumActions(); }

void VecEnv::ResetOne(int i) {
  const auto pick = level_rngs_[i].UniformInt(0, static_cast<int64_t>(levels_.size()));
  current_levels_[i] = levels_[pick];
  reset_indices_[i] = envs_[i]->EpisodeIndex();
  envs_[i]->Reset(current_levels_[i]);
  returns_[i] = 0.0;
  lengths_[i] = 0;
  histories_[i].clear();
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
    if (actions[i] < 0) {
      rewards_[i] = 0.0;
      ends_[i] = EpisodeEnd{};
      continue;
    }
    const StepResult r = env.Step(actions[i]);
    histories_[i].push_back(static_cast<uint8_t>(actions[i]));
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
      if (end_hook_) end_hook_(i, env);
      ResetOne(i);
    } else {
      env.WriteObs(mode_, obs_.data() + static_cast<size_t>(i) * obs_bytes_);
      directions_[i] = env.Direction();
    }
  }
}

void VecEnv::LoadState(std::string_view blob) {
  const VecEnvState state = VecEnvState::Parse(blob);
  if (static_cast<int>(state.envs.size()) != NumEnvs()) {
    throw core::RuntimeError("saved with " + std::to_string(state.envs.size()) +
                             " envs, this run has " + std::to_string(NumEnvs()));
  }
  SetState(state);
}

std::string VecEnvState::Serialize() const {
  core::BlobWriter w("miraVEC1", 1);
  w.U32(static_cast<uint32_t>(envs.size()));
  for (const auto& e : envs) {
    w.U64(e.level);
    w.U64(e.episode_index);
    w.String(std::string_view(reinterpret_cast<const char*>(e.actions.data()), e.actions.size()));
    w.F64(e.episode_return);
    w.I32(e.length);
    for (uint64_t word : e.level_rng) w.U64(word);
  }
  return w.Finish();
}

VecEnvState VecEnvState::Parse(std::string_view blob) {
  core::BlobReader in(blob, "miraVEC1", 1, "environment state");
  VecEnvState state;
  const uint32_t count = in.U32();
  if (count > 1'000'000) in.Fail("implausible env count");
  state.envs.resize(count);
  for (auto& e : state.envs) {
    e.level = in.U64();
    e.episode_index = in.U64();
    const std::string actions = in.String();
    e.actions.assign(actions.begin(), actions.end());
    e.episode_return = in.F64();
    e.length = in.I32();
    for (uint64_t& word : e.level_rng) word = in.U64();
  }
  in.ExpectEnd();
  return state;
}

VecEnvState VecEnv::GetState() const {
  VecEnvState state;
  state.envs.resize(envs_.size());
  for (int i = 0; i < NumEnvs(); ++i) {
    auto& e = state.envs[i];
    e.level = current_levels_[i];
    e.episode_index = reset_indices_[i];
    e.actions = histories_[i];
    e.episode_return = returns_[i];
    e.length = lengths_[i];
    e.level_rng = level_rngs_[i].GetState();
  }
  return state;
}

void VecEnv::SetState(const VecEnvState& state) {
  if (static_cast<int>(state.envs.size()) != NumEnvs()) {
    throw core::RuntimeError("environment state holds " + std::to_string(state.envs.size()) +
                             " envs, this run has " + std::to_string(NumEnvs()));
  }
  for (const auto& e : state.envs) {
    for (uint8_t a : e.actions) {
      if (a >= NumActions()) throw core::RuntimeError("environment state: action out of range");
    }
  }
  for (int i = 0; i < NumEnvs(); ++i) {
    const auto& e = state.envs[i];
    Env& env = *envs_[i];
    current_levels_[i] = e.level;
    reset_indices_[i] = e.episode_index;
    env.SetEpisodeIndex(e.episode_index);
    env.Reset(e.level);
    for (uint8_t a : e.actions) {
      if (env.Done()) throw core::RuntimeError("environment state: actions run past the episode");
      env.Step(a);
    }
    if (env.Done()) throw core::RuntimeError("environment state: the restored episode has ended");
    histories_[i] = e.actions;
    returns_[i] = e.episode_return;
    lengths_[i] = e.length;
    level_rngs_[i].SetState(e.level_rng);
    env.WriteObs(mode_, obs_.data() + static_cast<size_t>(i) * obs_bytes_);
    directions_[i] = env.Direction();
    rewards_[i] = 0.0;
    ends_[i] = EpisodeEnd{};
  }
}

}  // namespace mira::env
