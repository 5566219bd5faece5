// One episode that ended, as every part records it: the PPO rollout, the methods, episodes.csv,
// the checkpoint's recent episodes, and evaluation (eval/*.csv); success by one rule.
#pragma once

#include <cstdint>

#include "mira/env/env.h"  // IsSuccess

namespace mira::env {

struct Episode {
  int env_index = 0;  // the env slot it ran in
  uint64_t level = 0;
  double episode_return = 0.0;  // the environment's own return
  int length = 0;               // environment steps
  bool terminated = false;
  bool truncated = false;

  // MiniGrid's success (env::IsSuccess): the episode terminated with a positive reward.
  bool Success() const { return IsSuccess(terminated, episode_return); }
};

}  // namespace mira::env
