// An experiment: the config schema (every key, in one place), and a config resolved against the
// environment registry into what a run needs.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "mira/core/config.h"
#include "mira/env/env.h"
#include "mira/experiment/sections.h"
#include "mira/shaping/schedule.h"

namespace mira::experiment {

// Every key an experiment config may set. Built once; lives for the whole process.
const core::Schema& ExperimentSchema();

// The keys Experiment's typed sections are read from, each once ("shaping.xi" stands for the
// schedule's keys under it). The others are the run's identity and the env's (Experiment::env,
// obs and level seeds).
const std::vector<std::string>& TypedKeys();

// A validated experiment: the resolved config (which run folders save and errors point into) and
// what it says, typed. Code above experiment/ reads the typed members, not config keys.
struct Experiment {
  core::Config config;  // resolved (env defaults filled, inapplicable keys omitted)
  std::string name;     // experiment
  std::string variant;
  std::string method;
  uint64_t seed = 0;
  env::EnvParams env;  // resolved parameters
  env::ObsMode obs = env::ObsMode::kSymbolic;
  std::vector<uint64_t> train_levels;
  std::vector<uint64_t> unseen_levels;
  int threads = 1;   // threads
  int num_envs = 1;  // env.num_envs
  TrainSection train;
  PpoSection ppo;
  ModelSection model;
  MemorySection memory;
  ShapingSection shaping;
  LlmSection llm;
  SkillsSection skills;
  HrlSection hrl;
  SoleLlmSection sole_llm;
  LlmRsSection llm_rs;
  Llm4TeachSection llm4teach;
  EvalSection eval;
};

// Loads `path` (with its `extends` chain), applies `sets` ("key.path=value"), resolves and
// cross-checks it. Throws core::ConfigError naming the file, line and key.
Experiment LoadExperiment(const std::filesystem::path& path, const std::vector<std::string>& sets);

// An experiment that only names an env, for `mira envs show` and `mira bench env`: `env_sets`
// are env parameters ("size=5" or "env.size=5"), checked exactly as a config's env section.
Experiment EnvOnlyExperiment(const std::string& env_name, const std::vector<std::string>& env_sets,
                             const std::string& obs = "auto");

// Cross-key resolution of an already typed config (env defaults, observation mode, seeds).
Experiment ResolveExperiment(core::Config config);

// The ξ or η schedule under `prefix` ("shaping.xi", "shaping.eta") of a resolved config.
shaping::Schedule ScheduleFrom(const core::Config& config, const std::string& prefix);

// runs_root/<experiment>/<variant>/seed<k>.
std::filesystem::path DefaultRunDir(const Experiment& experiment,
                                    const std::filesystem::path& runs_root);

}  // namespace mira::experiment
