// Shared by the baseline tests: an experiment from YAML text (as `mira train` would load it),
// MiniGrid levels, and the simulated teacher's plan for a level.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mira/env/minigrid.h"
#include "mira/experiment/experiment.h"
#include "support/process.h"

namespace mira::test {

// A config for `method` on `env_name` (size 0: the env's default) with the response cache off
// (tests ask the simulated teacher directly), followed by `extra` YAML lines.
inline std::string BaselineYaml(const std::string& method, const std::string& env_name, int size,
                                const std::string& extra = "") {
  std::string y = "experiment: baseline\nmethod: ";
  y += method;
  y += "\nseed: 5\nenv:\n  name: ";
  y += env_name;
  y += "\n";
  if (size > 0) {
    y += "  size: ";
    y += std::to_string(size);
    y += "\n";
  }
  y += "  num_envs: 4\n  train_levels: {count: 30, start: 0}\n";
  y += "eval:\n  unseen_levels: {count: 10, start: 5000}\n";
  y += "llm:\n  cache_mode: 'off'\n";
  y += extra;
  return y;
}

// The experiment of `yaml`, written to `dir`/config.yaml, with `sets` ("key=value") applied.
inline experiment::Experiment ExperimentFrom(const TempDir& dir, const std::string& yaml,
                                             const std::vector<std::string>& sets = {}) {
  WriteText(dir / "config.yaml", yaml);
  return experiment::LoadExperiment(dir / "config.yaml", sets);
}

// Env parameters of a MiniGrid task (size and max_steps 0: the env's defaults).
inline env::EnvParams GridParams(const std::string& name, int size, int max_steps = 0) {
  env::EnvParams p;
  p.name = name;
  p.size = size;
  p.max_steps = max_steps;
  return p;
}

// A MiniGrid env of `params` at the start of `level`.
inline env::MiniGridEnv GridLevel(const env::EnvParams& params, uint64_t level) {
  env::MiniGridEnv e(params);
  e.Reset(level);
  return e;
}

}  // namespace mira::test
