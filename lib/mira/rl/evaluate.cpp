#include "mira/rl/evaluate.h"

#include <algorithm>

#include "mira/core/check.h"
#include "mira/core/rng.h"
#include "mira/nn/distributions.h"

namespace mira::rl {

std::vector<env::Episode> Evaluate(const nn::ActorCritic& net, const env::EnvParams& params,
                                   env::ObsMode mode, const std::vector<uint64_t>& levels,
                                   const EvalOptions& options) {
  MIRA_CHECK(!levels.empty() && options.episodes > 0 && options.parallel > 0,
             "nothing to evaluate");
  const int ob = env::ObsSize(mode);
  MIRA_CHECK(ob == net.ObsBytes(), "network input and env observation differ");
  const int a = net.NumActions();
  const int width = std::min(options.parallel, options.episodes);
  std::vector<std::unique_ptr<env::Env>> envs;
  for (int i = 0; i < width; ++i) {
    envs.push_back(env::MakeEnv(params));
    envs.back()->SetDynamicsStream(core::DeriveSeed(options.seed, "eval.dynamics", i));
  }
  auto ws = net.MakeWorkspace(width);
  core::Rng rng(core::DeriveSeed(options.seed, "eval"));
  std::vector<env::Episode> results(options.episodes);
  std::vector<int> slot_episode(width, -1);  // which episode each env plays, -1 = idle
  std::vector<uint8_t> obs(static_cast<size_t>(width) * ob);
  std::vector<int> dirs(width), rows(width);
  std::vector<float> logits(static_cast<size_t>(width) * a), values(width), log_probs(a);
  int next = 0;
  const auto start = [&](int slot) {
    if (next >= options.episodes) {
      slot_episode[slot] = -1;
      return;
    }
    slot_episode[slot] = next;
    results[next].level = levels[next % levels.size()];
    envs[slot]->Reset(results[next].level);
    ++next;
  };
  for (int i = 0; i < width; ++i) start(i);
  while (true) {
    int k = 0;
    for (int i = 0; i < width; ++i) {
      if (slot_episode[i] < 0) continue;
      envs[i]->WriteObs(mode, obs.data() + static_cast<size_t>(k) * ob);
      dirs[k] = envs[i]->Direction();
      rows[k] = i;
      ++k;
    }
    if (k == 0) break;
    net.Forward(std::span<const uint8_t>(obs).first(static_cast<size_t>(k) * ob),
                std::span<const int>(dirs).first(k), k, *ws,
                std::span<float>(logits).first(static_cast<size_t>(k) * a),
                std::span<float>(values).first(k));
    for (int j = 0; j < k; ++j) {
      const int i = rows[j];
      const auto row = std::span<const float>(logits).subspan(static_cast<size_t>(j) * a, a);
      int action = 0;
      if (options.greedy) {
        action = nn::Argmax<float>(row);
      } else {
        nn::LogSoftmax<float>(row, a, log_probs);
        action = nn::SampleCategorical<float>(log_probs, rng);
      }
      env::Episode& e = results[slot_episode[i]];
      Executed r;
      if (options.execute) {
        r = options.execute(i, *envs[i], action, e.length == 0);
      } else {
        const env::StepResult step = envs[i]->Step(action);
        r = {step.reward, 1, step.terminated, step.truncated};
      }
      e.episode_return += r.reward;
      e.length += r.steps;
      if (r.terminated || r.truncated) {
        e.terminated = r.terminated;
        e.truncated = r.truncated;
        start(i);
      }
    }
  }
  return results;
}

}  // namespace mira::rl
