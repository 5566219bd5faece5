#include "mira/run/resources.h"

#include <fmt/format.h>

#include "mira/core/error.h"
#include "mira/core/sys.h"
#include "mira/experiment/methods.h"

namespace mira::run {
namespace {

// "23.3 GiB", "512.0 MiB", "147 bytes".
std::string Size(double bytes) {
  static const char* kUnits[] = {"KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  if (bytes < 1024) return fmt::format("{:.0f} bytes", bytes);
  int unit = -1;
  while (bytes >= 1024 && unit < 5) {
    bytes /= 1024;
    ++unit;
  }
  return fmt::format("{:.1f} {}", bytes, kUnits[unit]);
}

}  // namespace

RolloutMemory EstimateRolloutMemory(const experiment::Experiment& x) {
  RolloutMemory m;
  const experiment::MethodInfo& method = experiment::DescribeMethod(x.method);
  if (!method.ppo_batches) return m;
  const uint64_t batch = static_cast<uint64_t>(x.train.batch_size);
  const uint64_t envs = static_cast<uint64_t>(x.num_envs);
  const uint64_t max_steps = static_cast<uint64_t>(x.env.max_steps);
  // Fragments stop every env at batch_size / num_envs frames (config-checked to divide).
  m.steps = x.train.batch_mode == rl::BatchMode::kFragments ? batch : batch + envs * max_steps;
  m.obs_bytes = static_cast<uint64_t>(env::ObsSize(x.obs));
  const env::EnvDescription* desc = env::FindEnv(x.env.name);
  const uint64_t actions = desc ? static_cast<uint64_t>(desc->num_actions) : 0;
  // Per env while collecting: the observation, log-probabilities (a float per action),
  // direction, action, episode step, value, reward, next value (4 bytes each) and the end flag;
  // flat for the update: the observation, log-probabilities, direction, action, value, reward,
  // advantage, return, env index, episode step and the end flag; and in both what the method
  // records besides (MIRA: each step's symbolic state, subgoal, distance and level).
  const uint64_t recorded = method.recorded_bytes_per_step;
  const uint64_t per_env = m.obs_bytes + 4 * actions + 6 * 4 + 1 + recorded;
  const uint64_t flat = m.obs_bytes + 4 * actions + 8 * 4 + 1 + recorded;
  // The per-env vectors grow by doubling as steps come in: up to twice what they hold. (MIRA on
  // 4096 RGB envs, 23 GB counted without that, was OOM-killed at 23 GB resident on a 24 GB
  // machine during its first rollout.)
  m.bytes_per_step = 2 * per_env + flat;
  return m;
}

void CheckRolloutMemory(const experiment::Experiment& x, uint64_t available_bytes,
                        const std::string& source) {
  const RolloutMemory m = EstimateRolloutMemory(x);
  if (m.Bytes() <= available_bytes) return;
  const core::Config& c = x.config;
  const bool fragments = x.train.batch_mode == rl::BatchMode::kFragments;
  const std::string steps =
      fragments
          ? fmt::format("fragments batches hold train.batch_size = {} steps", x.train.batch_size)
          : fmt::format(
                "complete_episodes batches hold up to train.batch_size {} + env.num_envs {} x "
                "env.max_steps {} = {} steps (every env finishes its episode once the batch is "
                "full)",
                x.train.batch_size, x.num_envs, x.env.max_steps, m.steps);
  const std::string lower =
      fragments ? "lower train.batch_size"
                : "lower env.num_envs, env.max_steps or train.batch_size, or set "
                  "train.batch_mode: fragments (batch_size / num_envs steps per env)";
  const std::string obs = x.obs == env::ObsMode::kRgb
                              ? fmt::format(", or env.obs: symbolic ({} bytes an observation)",
                                            env::ObsSize(env::ObsMode::kSymbolic))
                              : "";
  // Point at the key the user most likely raised.
  std::string key = fragments ? "train.batch_size" : "env.num_envs";
  for (const char* k : {"env.num_envs", "train.batch_size", "env.max_steps"}) {
    if (c.IsSet(k)) {
      key = k;
      break;
    }
  }
  throw c.ErrorAt(
      key,
      fmt::format("the rollout buffers alone need up to {}, more than the {} available "
                  "({}): {}, each up to {} ({}-byte {} observations and the step's other "
                  "records, per env while collecting and again in the batch); {}{}",
                  Size(static_cast<double>(m.Bytes())), Size(static_cast<double>(available_bytes)),
                  source, steps, Size(static_cast<double>(m.bytes_per_step)), m.obs_bytes,
                  env::ObsModeName(x.obs), lower, obs));
}

void CheckTrainingMemory(const experiment::Experiment& x) {
  if (const auto available = core::AvailableMemoryBytes()) {
    CheckRolloutMemory(x, available->bytes, available->source);
  }
}

}  // namespace mira::run
