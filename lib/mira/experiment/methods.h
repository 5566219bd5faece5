// The methods a run can use, declared once: name, what it is, the config sections it reads, how
// it is evaluated, what it needs, and the checks its config gets. The schema (`method`, the
// method-only sections), resolution, the resource estimate, the LLM setup, `mira eval` and
// `mira report` read this table; methods/registry.cpp pairs each entry with its maker.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mira/core/config.h"

namespace mira::experiment {

struct Experiment;

// How `mira eval` plays a method's runs, and the protocol name of its evaluation files.
enum class Evaluation {
  kPolicy,   // the learned actor-critic over primitive actions ("sampled" or "greedy")
  kOptions,  // the learned policy over skill options (hrl/options.json in the run folder)
  kPlans,    // nothing learned: the LLM's plans executed by skills ("plans")
};

struct MethodInfo {
  std::string name;     // the config's `method`
  std::string summary;  // a few words, for the schema's help
  // The method-only config sections it reads ("ppo.", "memory.", ...): another method's
  // sections are left out of its resolved config (ignored with a warning when set).
  std::vector<std::string> sections;
  // Collects PPO batches (train.batch_size frames per iteration) for an actor-critic.
  bool ppo_batches = false;
  Evaluation evaluation = Evaluation::kPolicy;
  // Bytes it records per rollout step besides PPO's own (the resource estimate).
  uint64_t recorded_bytes_per_step = 0;
  // Whether a run asks an LLM (an LLM client and its checks are set up).
  bool (*asks_llm)(const core::Config& config) = nullptr;
  // The method's own checks of a resolved config (may omit keys it does not read); throws
  // core::ConfigError at the key. nullptr: none.
  void (*check)(core::Config& config, const Experiment& experiment) = nullptr;
};

// Every method, in a stable order (the first is the floor every method must beat).
const std::vector<MethodInfo>& Methods();
// The method called `name`, or nullptr.
const MethodInfo* FindMethod(const std::string& name);
// A method the schema accepted (MIRA_CHECK: `name` is one).
const MethodInfo& DescribeMethod(const std::string& name);
// The union of the methods' sections, in the order they first appear in the table.
std::vector<std::string> MethodSections();
// Whether the run of `experiment` asks an LLM.
bool AsksLlm(const Experiment& experiment);

}  // namespace mira::experiment
