// The tests' small experiment, one definition instead of a copy per test file: DoorKey-5x5 on 8
// envs, 512-frame fragment batches, two PPO epochs of 128-sample minibatches, a learning rate of
// 1e-3. The fields are what the tests vary; `extra` appends whole sections (memory:, llm:, ...).
#pragma once

#include <cstdint>
#include <string>

namespace mira::test {

struct TinyConfig {
  std::string experiment = "tiny";
  std::string method = "ppo";
  int seed = 1;
  int threads = 2;
  int train_levels = 8;   // env.train_levels {count: N, start: 0}
  std::string obs = "";   // env.obs when set
  int eval_episodes = 0;  // > 0: eval on 10 unseen levels from 5000, this many episodes
  int64_t total_frames = 4096;
  int checkpoint_every = 2;
  std::string extra = "";  // more YAML, after the ppo section

  std::string Yaml() const {
    std::string y = "experiment: " + experiment + "\nmethod: " + method +
                    "\nseed: " + std::to_string(seed) + "\nthreads: " + std::to_string(threads) +
                    "\nenv:\n  name: doorkey\n  size: 5\n";
    if (!obs.empty()) y += "  obs: " + obs + "\n";
    y += "  num_envs: 8\n  train_levels: {count: " + std::to_string(train_levels) + ", start: 0}\n";
    if (eval_episodes > 0) {
      y += "eval:\n  unseen_levels: {count: 10, start: 5000}\n  episodes: " +
           std::to_string(eval_episodes) + "\n";
    }
    y += "train:\n  total_frames: " + std::to_string(total_frames) +
         "\n  batch_size: 512\n  batch_mode: fragments\n  checkpoint_every: " +
         std::to_string(checkpoint_every) +
         "\nppo:\n  learning_rate: 0.001\n  minibatch_size: 128\n  epochs: 2\n";
    return y + extra;
  }
};

}  // namespace mira::test
