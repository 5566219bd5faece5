#include "mira/experiment/experiment.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <functional>
#include <set>

#include "mira/core/check.h"
#include "mira/experiment/methods.h"
#include "mira/shaping/schedule.h"

namespace mira::experiment {
namespace fs = std::filesystem;
using core::Range;

namespace {

void ScheduleKeys(core::Schema& s, const std::string& prefix, const std::string& what, double start,
                  double end) {
  const Range unit{0.0, 1.0};
  s.Enum(prefix + ".kind", "linear", shaping::ScheduleKindNames(),
         what +
             " schedule over training progress: constant, linear, exponential, cosine, step, "
             "adaptive (moves from start to end as the success rate rises to success_target)");
  s.Float(prefix + ".start", start, Range{0.0, 1.0}, what + " at the start (constant: its value)");
  s.Float(prefix + ".end", end, Range{0.0, 1.0}, what + " the schedule moves to");
  s.Float(prefix + ".begin_at", 0.0, unit, "Progress (frames / total) where the change begins");
  s.Float(prefix + ".end_at", 0.4, unit, "linear, cosine: progress where `end` is reached");
  s.Float(prefix + ".half_life", 0.1, Range{0.0, 1.0, true},
          "exponential: progress over which the distance to `end` halves");
  s.FloatList(prefix + ".values", {}, Range{0.0, 1.0},
              "step: the values, one per interval between boundaries");
  s.FloatList(prefix + ".boundaries", {}, unit,
              "step: ascending progress points where the next value starts");
  s.Float(prefix + ".success_target", 0.9, Range{0.0, 1.0, true},
          "adaptive: success rate at which `end` is reached");
}

// Reads one key of a resolved config into its section member.
using SectionReader = std::function<void(const core::Config&, Experiment&)>;

// The keys of one config section, each declared in the schema together with the member of
// the section's struct (sections.h) it is read into: a key and its typed home are written once.
// A key left out of the resolved config (another method's) is read all the same: its value is
// the default or what a config set, as Config gives it.
template <class S>
class SectionKeys {
 public:
  SectionKeys(core::Schema& schema, std::vector<SectionReader>& readers,
              std::vector<std::string>& keys, S Experiment::*section, std::string prefix)
      : schema_(schema),
        readers_(readers),
        keys_(keys),
        section_(section),
        prefix_(std::move(prefix)) {}

  template <class T>
  SectionKeys& Int(const std::string& name, T S::*member, int64_t value, Range range,
                   std::string description) {
    const std::string key = Key(name);
    schema_.Int(key, value, range, std::move(description));
    Read([key, member](const core::Config& c, S& s) { s.*member = static_cast<T>(c.Int(key)); });
    return *this;
  }
  SectionKeys& Float(const std::string& name, double S::*member, double value, Range range,
                     std::string description) {
    const std::string key = Key(name);
    schema_.Float(key, value, range, std::move(description));
    Read([key, member](const core::Config& c, S& s) { s.*member = c.Float(key); });
    return *this;
  }
  SectionKeys& Bool(const std::string& name, bool S::*member, bool value, std::string description) {
    const std::string key = Key(name);
    schema_.Bool(key, value, std::move(description));
    Read([key, member](const core::Config& c, S& s) { s.*member = c.Bool(key); });
    return *this;
  }
  SectionKeys& String(const std::string& name, std::string S::*member, std::string value,
                      std::string description) {
    const std::string key = Key(name);
    schema_.String(key, value, std::move(description));
    Read([key, member](const core::Config& c, S& s) { s.*member = c.Str(key); });
    return *this;
  }
  // One of `choices` (names), kept as its name.
  SectionKeys& Choice(const std::string& name, std::string S::*member, std::string value,
                      std::vector<std::string> choices, std::string description) {
    const std::string key = Key(name);
    schema_.Enum(key, value, std::move(choices), std::move(description));
    Read([key, member](const core::Config& c, S& s) { s.*member = c.Str(key); });
    return *this;
  }
  // One of `choices`, read as the value paired with its name.
  template <class E>
  SectionKeys& Enum(const std::string& name, E S::*member, const std::string& value,
                    std::vector<std::pair<std::string, E>> choices, std::string description) {
    const std::string key = Key(name);
    std::vector<std::string> names;
    for (const auto& [n, e] : choices) names.push_back(n);
    schema_.Enum(key, value, names, std::move(description));
    Read([key, member, choices](const core::Config& c, S& s) {
      const std::string& chosen = c.Str(key);
      const auto it = std::find_if(choices.begin(), choices.end(),
                                   [&](const auto& choice) { return choice.first == chosen; });
      MIRA_CHECK(it != choices.end(), "an enum value passed the schema without a binding");
      s.*member = it->second;
    });
    return *this;
  }
  SectionKeys& IntList(const std::string& name, std::vector<int64_t> S::*member,
                       std::vector<int64_t> value, Range range, std::string description) {
    const std::string key = Key(name);
    schema_.IntList(key, value, range, std::move(description));
    Read([key, member](const core::Config& c, S& s) { s.*member = c.IntList(key); });
    return *this;
  }

 private:
  std::string Key(const std::string& name) {
    keys_.push_back(prefix_ + "." + name);
    return keys_.back();
  }
  void Read(std::function<void(const core::Config&, S&)> read) {
    readers_.push_back([section = section_, read = std::move(read)](
                           const core::Config& c, Experiment& x) { read(c, x.*section); });
  }

  core::Schema& schema_;
  std::vector<SectionReader>& readers_;
  std::vector<std::string>& keys_;
  S Experiment::*section_;
  std::string prefix_;
};

// The schema, how each section key is read into its typed member (`readers`) and those keys.
core::Schema BuildSchema(std::vector<SectionReader>& readers, std::vector<std::string>& keys) {
  std::vector<std::string> env_names;
  for (const auto& e : env::ListEnvs()) env_names.push_back(e.name);
  core::Schema s;
  SectionKeys train_keys(s, readers, keys, &Experiment::train, "train");
  SectionKeys ppo_keys(s, readers, keys, &Experiment::ppo, "ppo");
  SectionKeys model_keys(s, readers, keys, &Experiment::model, "model");
  SectionKeys memory_keys(s, readers, keys, &Experiment::memory, "memory");
  SectionKeys shaping_keys(s, readers, keys, &Experiment::shaping, "shaping");
  SectionKeys llm_keys(s, readers, keys, &Experiment::llm, "llm");
  SectionKeys skills_keys(s, readers, keys, &Experiment::skills, "skills");
  SectionKeys hrl_keys(s, readers, keys, &Experiment::hrl, "hrl");
  SectionKeys sole_llm_keys(s, readers, keys, &Experiment::sole_llm, "sole_llm");
  SectionKeys llm_rs_keys(s, readers, keys, &Experiment::llm_rs, "llm_rs");
  SectionKeys llm4teach_keys(s, readers, keys, &Experiment::llm4teach, "llm4teach");
  SectionKeys eval_keys(s, readers, keys, &Experiment::eval, "eval");
  // Identity of the run.
  s.String("experiment", "",
           "Experiment name, the first level of the run folder; \"\" = the config file's name");
  s.String("variant", "", "Variant name, the second level of the run folder; \"\" = the method");
  s.Int("seed", 0, Range{0.0, 9007199254740991.0},
        "Run seed: every random stream (policy, level choice) derives from it");
  std::vector<std::string> method_names;
  std::string method_help = "Method:";
  for (const MethodInfo& m : Methods()) {
    method_help += (method_names.empty() ? " " : "; ") + m.name + " (" + m.summary + ")";
    method_names.push_back(m.name);
  }
  s.Enum("method", std::nullopt, method_names, method_help);
  s.Int("threads", 2, Range{1.0, 64.0},
        "Threads for network work; results are bit-identical for a given seed and thread count");
  // Environment.
  s.Enum("env.name", std::nullopt, env_names, "Environment (see `mira envs list`)");
  // Every env parameter (env.cpp's ParamFields); a name an env's parameter had before (its
  // ParamDoc::former_name) still reads as the parameter.
  for (const env::ParamField& f : env::ParamFields()) {
    const std::string key = "env." + f.name;
    if (f.int_member != nullptr) {
      s.Int(key, f.int_unset, Range{f.min, f.max}, f.description);
    } else {
      s.Bool(key, f.bool_unset, f.description);
    }
    std::vector<std::string> former;
    for (const auto& e : env::ListEnvs()) {
      for (const env::ParamDoc& doc : e.params) {
        if (doc.name == f.name && !doc.former_name.empty() &&
            std::find(former.begin(), former.end(), doc.former_name) == former.end()) {
          former.push_back(doc.former_name);
        }
      }
    }
    for (const auto& name : former) s.Alias("env." + name, key);
  }
  s.Enum("env.obs", "auto", {"auto", "symbolic", "rgb", "index"},
         "Observation: 7x7x3 symbolic, 56x56x3 RGB agent view, state index; auto = the env's "
         "default");
  s.Int("env.num_envs", 16, Range{1.0, 4096.0}, "Environments stepped together");
  s.Levels("env.train_levels",
           core::LevelSet{[] {
                            std::vector<uint64_t> v(64);
                            for (size_t i = 0; i < v.size(); ++i) v[i] = i;
                            return v;
                          }(),
                          true},
           "Level seeds training episodes are drawn from");
  // Evaluation.
  s.Levels("eval.unseen_levels",
           core::LevelSet{[] {
                            std::vector<uint64_t> v(100);
                            for (size_t i = 0; i < v.size(); ++i) v[i] = 100000 + i;
                            return v;
                          }(),
                          true},
           "Level seeds never trained on, for `eval --seeds unseen`; disjoint from train_levels");
  // Training loop.
  train_keys.Int("total_frames", &TrainSection::total_frames, 100000, Range{1.0, 1e12},
                 "Environment steps to train for");
  train_keys.Int("batch_size", &TrainSection::batch_size, 1024, Range{1.0, 1e8},
                 "Environment steps collected per iteration (the paper's batch size)");
  train_keys.Enum(
      "batch_mode", &TrainSection::batch_mode, "complete_episodes",
      {{"complete_episodes", rl::BatchMode::kCompleteEpisodes},
       {"fragments", rl::BatchMode::kFragments}},
      "complete_episodes: envs finish their episodes once batch_size steps are in (RLlib); "
      "fragments: batch_size / num_envs steps per env");
  train_keys.Int("checkpoint_every", &TrainSection::checkpoint_every, 10, Range{0.0, 1e9},
                 "Iterations between checkpoints (0 = only at the end)");
  train_keys.Bool("tensorboard", &TrainSection::tensorboard, true,
                  "Also write progress.csv's scalars as TensorBoard event files in the run's tb/");
  train_keys.Int("stats_window", &TrainSection::stats_window, 100, Range{1.0, 1e6},
                 "Finished episodes averaged in the rollout/* columns (as Stable-Baselines3)");
  // PPO (the paper's Reproducibility tables; RLlib's PPOConfig defaults elsewhere).
  const Range positive{0.0, std::nullopt, true};
  const Range non_negative{0.0, std::nullopt};
  const Range unit{0.0, 1.0};
  ppo_keys.Float("learning_rate", &PpoSection::learning_rate, 2.5e-4, positive,
                 "Adam step size (the paper's learning rate)");
  ppo_keys.Enum("lr_schedule", &PpoSection::lr_schedule, "constant",
                {{"constant", LrScheduleKind::kConstant}, {"linear", LrScheduleKind::kLinear}},
                "constant, or linear decay to ppo.lr_final over the run");
  ppo_keys.Float("lr_final", &PpoSection::lr_final, 0.0, non_negative,
                 "Final learning rate of the linear schedule");
  ppo_keys.Float("adam_eps", &PpoSection::adam_eps, 1e-8, positive, "Adam epsilon");
  ppo_keys.Int("minibatch_size", &PpoSection::minibatch_size, 64, Range{1.0, 1e7},
               "Samples per SGD minibatch");
  ppo_keys.Int("epochs", &PpoSection::epochs, 4, Range{1.0, 1000.0}, "Passes over each batch");
  ppo_keys.Float("entropy_coef", &PpoSection::entropy_coef, 0.01, non_negative,
                 "Entropy bonus coefficient");
  ppo_keys.Float("gamma", &PpoSection::gamma, 0.99, unit, "Discount factor");
  ppo_keys.Float("gae_lambda", &PpoSection::gae_lambda, 0.95, unit, "GAE lambda");
  ppo_keys.Float("clip", &PpoSection::clip, 0.3, Range{0.0, 1.0, true},
                 "Surrogate ratio clip (RLlib default 0.3)");
  ppo_keys.Float("value_coef", &PpoSection::value_coef, 1.0, non_negative,
                 "Value loss coefficient (RLlib default 1.0)");
  ppo_keys.Float("value_clip", &PpoSection::value_clip, 0.0, non_negative,
                 "Clip the value's change to +-value_clip (PPO2 style); 0 = off");
  ppo_keys.Float(
      "kl_coef", &PpoSection::kl_coef, 0.2, non_negative,
      "Initial KL penalty coefficient, adapted towards kl_target (RLlib); 0 = no penalty");
  ppo_keys.Float("kl_target", &PpoSection::kl_target, 0.01, positive,
                 "KL the adaptive penalty aims for");
  ppo_keys.Float("kl_stop", &PpoSection::kl_stop, 0.0, non_negative,
                 "Stop an iteration's epochs once a minibatch's KL exceeds this; 0 = off");
  ppo_keys.Float("max_grad_norm", &PpoSection::max_grad_norm, 0.0, non_negative,
                 "Global gradient-norm clip; 0 = off");
  ppo_keys.Float("grad_spike_clip", &PpoSection::grad_spike_clip, 0.0, non_negative,
                 "Cut a minibatch's gradient norm to this multiple of the median of the last "
                 "grad_spike_window norms (spikes only; usual updates pass); 0 = off");
  ppo_keys.Int("grad_spike_window", &PpoSection::grad_spike_window, 100, Range{1.0, 1e6},
               "Minibatch updates whose gradient norms grad_spike_clip takes the median of");
  ppo_keys.Bool("normalize_advantages", &PpoSection::normalize_advantages, true,
                "Standardise advantages over each batch");
  // Network.
  model_keys.IntList("conv_channels", &ModelSection::conv_channels, {16, 32, 64},
                     Range{1.0, 1024.0},
                     "Channels of the 2x2 convolutions (symbolic and RGB encoders)");
  model_keys.Int(
      "rgb_tile_channels", &ModelSection::rgb_tile_channels, 16, Range{1.0, 1024.0},
      "Channels of the RGB encoder's first 8x8/stride-8 convolution (one output per tile)");
  model_keys.IntList("mlp_hidden", &ModelSection::mlp_hidden, {64}, Range{1.0, 4096.0},
                     "Hidden widths of the state-index (FrozenLake) encoder");
  model_keys.Bool("use_direction", &ModelSection::use_direction, true,
                  "Join the agent's direction (one-hot) to the features");
  model_keys.Int("head_hidden", &ModelSection::head_hidden, 64, Range{1.0, 4096.0},
                 "Width of the tanh actor and critic layers");
  model_keys.Bool("shared_trunk", &ModelSection::shared_trunk, false,
                  "One hidden layer shared by actor and critic");
  model_keys.Enum("init", &ModelSection::init, "orthogonal",
                  {{"orthogonal", nn::ActorCriticSpec::Init::kOrthogonal},
                   {"torch_ac", nn::ActorCriticSpec::Init::kTorchAc}},
                  "Parameter init: orthogonal with PPO gains, or the Python MiniGrid reference's "
                  "(torch-ac: unit-norm Gaussian Linear rows, PyTorch's default conv init)");
  // MIRA: the memory graph.
  s.String("memory.init", "",
           "Graph file the memory starts from (offline prior; relative to the config file); \"\" "
           "= an empty graph");
  memory_keys.Int(
      "oracle_from_stage", &MemorySection::oracle_from_stage, -1, Range{-1.0, 100.0},
      "Start from an oracle prior instead (the env's shortest plans on the training levels, "
      "segments from this plan stage on; DoorKey 2 = after the key); -1 = off");
  memory_keys.Enum(
      "frame", &MemorySection::frame, "target",
      {{"target", memory::Frame::kTarget}, {"level", memory::Frame::kLevel}},
      "Where segments' cells are measured from: target = relative to their phase's target "
      "(key, door, goal), so a segment guides every level with that phase; level = the level's "
      "own cells, guiding only the level it was recorded on");
  memory_keys.Int(
      "prune_window", &MemorySection::prune_window, 100, Range{0.0, 1e9},
      "W: episodes (on a segment's own level, or every episode for target-frame segments) "
      "without a contribution before it is pruned; 0 = never");
  memory_keys.Int("max_nodes", &MemorySection::max_nodes, 0, Range{0.0, 1e9},
                  "Cap on segments (lowest c*r_hat evicted first); 0 = no cap");
  memory_keys.Enum(
      "prune_clock", &MemorySection::prune_clock, "stage",
      {{"stage", memory::Graph::TargetClock::kStage},
       {"episode", memory::Graph::TargetClock::kEpisode}},
      "The episodes a target-frame segment's prune window counts: those that reached its "
      "plan stage (where it could have been used), or every episode (the earlier rule, which "
      "pruned a prior segment for a stage the agent had not reached yet)");
  memory_keys.Float("delta_c", &MemorySection::delta_c, 0.1, Range{0.0, 1.0},
                    "Confidence an agent re-validation adds");
  memory_keys.Enum(
      "agent_segments", &MemorySection::agent_segments, "successful",
      {{"successful", AgentSegments::kSuccessful},
       {"completed", AgentSegments::kCompleted},
       {"off", AgentSegments::kOff}},
      "Agent segments offered to the graph: completed subgoal phases of successful episodes, "
      "of any finished episode, or none");
  memory_keys.Float("agent_min_r_hat", &MemorySection::agent_min_r_hat, 0.5, Range{0.0, 1.0},
                    "Smallest r_hat of an agent segment offered to the graph");
  memory_keys.Float(
      "validate_fraction", &MemorySection::validate_fraction, 0.5, Range{0.0, 1.0},
      "An agent phase re-validates a node when this fraction of its aligned steps match the "
      "node's cell and action");
  memory_keys.Int("snapshot_every", &MemorySection::snapshot_every, 10, Range{0.0, 1e9},
                  "Iterations between graph snapshots in memory/ (0 = only at the end)");
  // MIRA: the shaped advantage.
  ScheduleKeys(s, "shaping.xi", "Utility weight xi", 0.25, 0.0);
  ScheduleKeys(s, "shaping.eta", "Advantage weight eta", 0.5, 1.0);
  shaping_keys.Float("delta", &ShapingSection::delta, 0.9, Range{0.0, 1.0, false, true},
                     "delta < 1: xi <= delta * eta is checked at load and enforced while training");
  shaping_keys.Enum(
      "order", &ShapingSection::order, "after_normalisation",
      {{"after_normalisation", ShapingOrder::kAfterNormalisation},
       {"before_normalisation", ShapingOrder::kBeforeNormalisation}},
      "Where the Ae = eta*A + xi*U step sits: after advantage normalisation (U scaled to the "
      "normalised A), or before it (U scaled to the raw A, then Ae normalised)");
  shaping_keys.Float("adv_floor", &ShapingSection::adv_floor, 0.05, non_negative,
                     "U is scaled by max(mean |A|, adv_floor) (Assumption 1b with a floor)");
  shaping_keys.Float("sim_high", &ShapingSection::sim_high, 1.0, Range{0.0, 1.0},
                     "Similarity: same cell, direction and action");
  shaping_keys.Float("sim_mid", &ShapingSection::sim_mid, 0.7, Range{0.0, 1.0},
                     "Similarity: same cell and action");
  shaping_keys.Float("sim_low", &ShapingSection::sim_low, 0.4, Range{0.0, 1.0},
                     "Similarity: otherwise, directions one turn apart (+-1 mod 4)");
  shaping_keys.Enum(
      "alignment", &ShapingSection::alignment, "unfold",
      {{"unfold", shaping::Alignment::kUnfold}, {"tail", shaping::Alignment::kTail}},
      "How agent steps pair with a segment's: unfold = each step with the segment's step at "
      "its cell, as the run unfolds (credit partway along a segment); tail = the run's last n "
      "steps with the segment's last n (credit only where a run ends as the segment does)");
  shaping_keys.Enum(
      "goal_tokens", &ShapingSection::goal_tokens, "entity_phase",
      {{"entity_phase", GoalTokens::kEntityPhase},
       {"entity_colour_phase", GoalTokens::kEntityColourPhase}},
      "Tokens goal alignment rho compares: entity and action phase (the paper's), or also "
      "the colour a subgoal names");
  // LLM guidance.
  llm_keys.Enum("provider", &LlmSection::provider, "simulated",
                {{"simulated", ProviderKind::kSimulated},
                 {"openai", ProviderKind::kOpenAi},
                 {"replay", ProviderKind::kReplay}},
                "simulated: the built-in teacher (no network; a simulation, not a language model); "
                "openai: an OpenAI-compatible chat-completions server; replay: answers from "
                "llm.cache_dir only");
  llm_keys.Enum("replay_of", &LlmSection::replay_of, "simulated",
                {{"simulated", ProviderKind::kSimulated}, {"openai", ProviderKind::kOpenAi}},
                "Replay: the provider whose cached answers are replayed");
  llm_keys.String("base_url", &LlmSection::base_url, "http://127.0.0.1:8000/v1",
                  "openai: server base URL (OpenAI, vLLM, llama.cpp server, Ollama's /v1)");
  s.String("llm.api_key_env", "OPENAI_API_KEY",
           "openai: environment variable holding the API key (never a file; a loopback "
           "base_url needs none, unless the variable is named here: then it must be set)");
  llm_keys.Enum(
      "token_limit_field", &LlmSection::token_limit_field, "auto",
      {{"auto", llm::TokenLimitField::kAuto},
       {"max_tokens", llm::TokenLimitField::kMaxTokens},
       {"max_completion_tokens", llm::TokenLimitField::kMaxCompletionTokens}},
      "openai: the request field of llm.max_tokens: auto = max_tokens (what local servers "
      "read), max_completion_tokens once the model refuses it (OpenAI's o-series)");
  llm_keys.Float("connect_timeout_s", &LlmSection::connect_timeout_s, 10.0,
                 Range{0.0, 3600.0, true}, "openai: connect timeout");
  llm_keys.Float("timeout_s", &LlmSection::timeout_s, 120.0, Range{0.0, 36000.0, true},
                 "openai: total request timeout");
  llm_keys.Int("max_retries", &LlmSection::max_retries, 5, Range{0.0, 100.0},
               "openai: retries on 408/409/429/5xx and transport errors");
  llm_keys.Choice("profile", &LlmSection::profile, "accurate_segmented",
                  {"accurate_segmented", "full", "wasteful", "unreliable"},
                  "Simulated teacher profile (see the README)");
  llm_keys.Float("wrong_action_rate", &LlmSection::wrong_action_rate, -1.0, Range{-1.0, 1.0},
                 "Simulated teacher: rate of wrong actions; -1 = the profile's");
  llm_keys.Float("hallucination_rate", &LlmSection::hallucination_rate, -1.0, Range{-1.0, 1.0},
                 "Simulated teacher: rate of hallucinated segment starts; -1 = the profile's");
  llm_keys.Bool("confident", &LlmSection::confident, true,
                "Simulated teacher: its errors carry high token probabilities (false: low)");
  llm_keys.Float("latency_ms", &LlmSection::latency_ms, 0.0, non_negative,
                 "Simulated teacher: wait per request");
  llm_keys.Int("teacher_seed", &LlmSection::teacher_seed, 0, Range{0.0, 9007199254740991.0},
               "Simulated teacher's seed");
  llm_keys.String("model", &LlmSection::model, "",
                  "Model name sent to the provider (part of the cache key)");
  llm_keys.Float(
      "temperature", &LlmSection::temperature, 0.7, Range{0.0, 2.0},
      "Sampling temperature (k-sample agreement needs it above 0: at 0 identical samples "
      "agree, right or wrong)");
  llm_keys.Int("max_tokens", &LlmSection::max_tokens, 1024, Range{1.0, 1e6},
               "Completion token limit");
  llm_keys.Int("samples", &LlmSection::samples, 3, Range{1.0, 32.0},
               "k: samples for agreement when log-probs are missing");
  llm_keys.Enum("logprobs", &LlmSection::logprobs, "auto",
                {{"auto", llm::LogprobsMode::kAuto},
                 {"on", llm::LogprobsMode::kOn},
                 {"off", llm::LogprobsMode::kOff}},
                "Token log-probabilities: auto (use them when the provider gives them), on, off "
                "(always k-sample agreement)");
  llm_keys.Bool("screening", &LlmSection::screening, true,
                "Screen answers (off: the paper's no-screening ablation)");
  llm_keys.Float("tau", &LlmSection::tau, 0.65, Range{0.0, 1.0},
                 "Geometric-mean token probability threshold");
  llm_keys.Enum(
      "confidence_unit", &LlmSection::confidence_unit, "completion",
      {{"completion", llm::ConfidenceUnit::kCompletion}, {"value", llm::ConfidenceUnit::kValue}},
      "What a token-probability confidence is taken over: completion (the paper: the whole "
      "answer) or value (each quoted value, a plan step or an action, on its own; the "
      "answer's confidence is the lowest)");
  llm_keys.Float("agreement", &LlmSection::agreement, 2.0 / 3.0, Range{0.0, 1.0},
                 "k-sample agreement threshold");
  llm_keys.String("cache_dir", &LlmSection::cache_dir, "llm-cache",
                  "Response cache folder (relative to the working folder), shared by runs");
  llm_keys.Enum("cache_mode", &LlmSection::cache_mode, "read_write",
                {{"read_write", llm::CacheMode::kReadWrite},
                 {"read_only", llm::CacheMode::kReadOnly},
                 {"off", llm::CacheMode::kOff}},
                "Response cache use");
  llm_keys.Enum(
      "on_miss", &LlmSection::miss_is_error, "skip", {{"skip", false}, {"error", true}},
      "Replay provider: a request not in the cache fails screening (skip) or stops the run");
  llm_keys.Int("offline_queries", &LlmSection::offline_queries, 0, Range{0.0, 1e6},
               "Offline prompts: one per training level, the first N of env.train_levels (MIRA's "
               "prior); 0 = none");
  llm_keys.String("offline_prompt", &LlmSection::offline_prompt, "",
                  "Offline prompt template file; \"\" = the built-in <env>.offline.v1.txt");
  llm_keys.Int(
      "online_budget", &LlmSection::online_budget, 0, Range{0.0, 1e6},
      "Online queries allowed over the run (the paper's 0 / 10 / 20); 0 = no online guidance");
  llm_keys.Enum(
      "online_trigger_scope", &LlmSection::trigger_per_stage, "phase",
      {{"phase", true}, {"episode", false}},
      "What the online trigger counts: phase = per plan stage, consecutive failed episodes that "
      "ended in that stage with zero utility on its steps (the question is about that stage); "
      "episode = consecutive finished episodes with zero utility everywhere");
  llm_keys.Int("online_trigger", &LlmSection::online_trigger, 5, Range{1.0, 1e6},
               "Ask online after this many consecutive episodes of the trigger's kind");
  llm_keys.Int("online_cooldown", &LlmSection::online_cooldown, 20, Range{0.0, 1e9},
               "Episodes between online queries at least");
  llm_keys.Float("online_min_xi", &LlmSection::online_min_xi, 0.05, non_negative,
                 "No online query once xi is below this");
  llm_keys.Int("online_views", &LlmSection::online_views, 4, Range{1.0, 64.0},
               "Partial views an online prompt carries: the last ones of the stuck stage where its "
               "target was in view (phase trigger), or the episode's last steps");
  llm_keys.String("online_prompt", &LlmSection::online_prompt, "",
                  "Online prompt template file; \"\" = the built-in <env>.online.v1.txt");
  llm_keys.Float(
      "switch_at", &LlmSection::switch_at, 1.0, Range{0.0, 1.0},
      "Training progress from which online questions go to another teacher (the paper's "
      "late switch, Q5): llm.switch_profile, screened as llm.switch_screening; 1 = never");
  llm_keys.Choice("switch_profile", &LlmSection::switch_profile, "unreliable",
                  {"accurate_segmented", "full", "wasteful", "unreliable"},
                  "Simulated teacher profile asked after llm.switch_at");
  llm_keys.Bool("switch_screening", &LlmSection::switch_screening, false,
                "Screening of the answers asked after llm.switch_at");
  llm_keys.Float(
      "switch_wrong_action_rate", &LlmSection::switch_wrong_action_rate, -1.0, Range{-1.0, 1.0},
      "Rate of wrong answers of the teacher asked after llm.switch_at; -1 = its profile's "
      "(llm.wrong_action_rate sets the first teacher's only)");
  llm_keys.Bool(
      "switch_confident", &LlmSection::switch_confident, true,
      "Whether the teacher asked after llm.switch_at gives its wrong parts high token "
      "probabilities (false: low ones, which token screening can catch; as llm.confident)");
  llm_keys.Enum(
      "injection_scope", &LlmSection::injection_scope, "situation",
      {{"situation", llm::InjectionOptions::Scope::kSituation},
       {"all_envs", llm::InjectionOptions::Scope::kAllEnvs}},
      "Soft logit injection acts on: situation = every env playing the asked level while in the "
      "asked plan stage, until it completes the stage, fading with llm.injection_half_life; "
      "all_envs = every env from the answer on, for llm.injection_steps steps or until its "
      "stage changes, the penalty times xi_t / xi_0");
  llm_keys.Bool(
      "injection_in_loss", &LlmSection::injection_in_loss, true,
      "The injected bias is added to the learner's logits in the PPO loss too, so the ratios "
      "and the KL term do not distil it into the network (situation scope)");
  llm_keys.Float("injection_penalty", &LlmSection::injection_penalty, 2.0, non_negative,
                 "Soft logit injection: penalty on discouraged actions' logits");
  llm_keys.Float("injection_cap", &LlmSection::injection_cap, 3.0, non_negative,
                 "Largest injection penalty");
  llm_keys.Int(
      "injection_steps", &LlmSection::injection_steps, 0, Range{0.0, 1e6},
      "Steps an injection may bias per env and stage visit (all_envs: per answer); 0 = until "
      "the stage is completed");
  llm_keys.Float("injection_half_life", &LlmSection::injection_half_life, 100000.0, non_negative,
                 "Frames over which a situation injection's penalty halves; 0 = it never fades");
  llm_keys.String(
      "plan_prompt", &LlmSection::plan_prompt, "",
      "Plan prompt template file (sole_llm, llm_rs); \"\" = the built-in <env>.plan.v1.txt");
  llm_keys.String(
      "teach_prompt", &LlmSection::teach_prompt, "",
      "Next-skill prompt template file (llm4teach); \"\" = the built-in <env>.teach.v1.txt");
  // The baselines.
  skills_keys.Int("step_cap", &SkillsSection::step_cap, 100, Range{1.0, 1e6},
                  "Actions a skill may take before it counts as failed");
  hrl_keys.Int("option_steps", &HrlSection::option_steps, 64, Range{1.0, 1e6},
               "HRL: steps an option may take before the high-level policy decides again");
  hrl_keys.Bool("primitive_actions", &HrlSection::primitive_actions, false,
                "HRL: the primitive actions are options too (one step each)");
  sole_llm_keys.Int(
      "max_replans", &SoleLlmSection::max_replans, 3, Range{0.0, 1000.0},
      "Sole-LLM: questions again per episode when a plan step fails or the plan ends early");
  llm_rs_keys.Int("verifier_rounds", &LlmRsSection::verifier_rounds, 3, Range{0.0, 100.0},
                  "LLM-RS: rounds of verifier feedback per level after the first plan");
  llm_rs_keys.Float("coef", &LlmRsSection::coef, 1.0, non_negative,
                    "LLM-RS: scale of the shaping reward gamma * phi(s') - phi(s)");
  llm4teach_keys.Int(
      "samples", &Llm4TeachSection::samples, 10, Range{1.0, 32.0},
      "LLM4Teach: samples per new observation sentence (their frequencies are the teacher's "
      "plan probabilities)");
  llm4teach_keys.Float("lambda_start", &Llm4TeachSection::lambda_start, 10.0, non_negative,
                       "LLM4Teach: distillation weight at the first iteration");
  llm4teach_keys.Float("lambda_decay", &Llm4TeachSection::lambda_decay, 0.005, non_negative,
                       "LLM4Teach: decrease of the distillation weight per iteration");
  llm4teach_keys.Float("lambda_floor", &Llm4TeachSection::lambda_floor, 0.1, non_negative,
                       "LLM4Teach: lowest distillation weight while it is on");
  llm4teach_keys.Int("lambda_stop", &Llm4TeachSection::lambda_stop, 3000, Range{0.0, 1e9},
                     "LLM4Teach: iteration from which the teacher is no longer asked or distilled");
  llm4teach_keys.Bool(
      "memory", &Llm4TeachSection::memory, true,
      "LLM4Teach: the observation sentence covers everything seen this episode (false: the "
      "current view only)");
  // Evaluation.
  eval_keys.Int("episodes", &EvalSection::episodes, 100, Range{1.0, 1e7},
                "Episodes per evaluation");
  eval_keys.Bool("greedy", &EvalSection::greedy, false,
                 "Evaluate with the most likely action instead of sampling");
  return s;
}

bool ValidName(const std::string& s) {
  if (s.empty() || s == "." || s == "..") return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
}

}  // namespace

shaping::Schedule ScheduleFrom(const core::Config& c, const std::string& prefix) {
  shaping::Schedule s;
  const std::string kind = c.Str(prefix + ".kind");
  for (size_t i = 0; i < shaping::ScheduleKindNames().size(); ++i) {
    if (shaping::ScheduleKindNames()[i] == kind) s.kind = static_cast<shaping::ScheduleKind>(i);
  }
  const auto get = [&](const char* f, double& out) {
    const std::string key = prefix + "." + f;
    if (!c.Omitted(key)) out = c.Float(key);
  };
  get("start", s.start);
  get("end", s.end);
  get("begin_at", s.begin_at);
  get("end_at", s.end_at);
  get("half_life", s.half_life);
  get("success_target", s.success_target);
  if (!c.Omitted(prefix + ".values")) s.values = c.FloatList(prefix + ".values");
  if (!c.Omitted(prefix + ".boundaries")) s.boundaries = c.FloatList(prefix + ".boundaries");
  return s;
}

namespace {

struct BoundSchema {
  std::vector<SectionReader> readers;
  std::vector<std::string> keys;  // the section keys the readers read, and ReadSections' own
  core::Schema schema;
};

// Keys ReadSections reads itself (the schedules' fields by prefix).
const char* const kOwnKeys[] = {"threads",    "env.num_envs", "memory.init",
                                "shaping.xi", "shaping.eta",  "llm.api_key_env"};

const BoundSchema& Bound() {
  static const BoundSchema bound = [] {
    BoundSchema b;
    b.schema = BuildSchema(b.readers, b.keys);
    for (const char* key : kOwnKeys) b.keys.emplace_back(key);
    return b;
  }();
  return bound;
}

// memory.init, relative to the config file that set it (a --set value: to the working folder).
fs::path InitPath(const core::Config& c) {
  const fs::path p = c.Str("memory.init");
  if (p.empty() || p.is_absolute()) return p;
  const core::SourceLocation where = c.Where("memory.init");
  // A --set value, or one no file gave (an unset key is "" and returned above).
  if (where.file.empty() || where.FromSet()) return p;
  return fs::path(where.file).parent_path() / p;
}

// The typed sections of a resolved config.
void ReadSections(Experiment& x) {
  const core::Config& c = x.config;
  for (const SectionReader& read : Bound().readers) read(c, x);
  x.threads = static_cast<int>(c.Int("threads"));
  x.num_envs = static_cast<int>(c.Int("env.num_envs"));
  x.memory.init = InitPath(c);
  x.shaping.xi = ScheduleFrom(c, "shaping.xi");
  x.shaping.eta = ScheduleFrom(c, "shaping.eta");
  x.llm.api_key_env = c.Str("llm.api_key_env");
  x.llm.api_key_env_set = c.IsSet("llm.api_key_env");
}

}  // namespace

const core::Schema& ExperimentSchema() { return Bound().schema; }

const std::vector<std::string>& TypedKeys() { return Bound().keys; }

namespace {

// Resolves `raw` after one warning line per former key name it used.
core::Config ResolveRaw(const core::RawConfig& raw) {
  for (const std::string& note : raw.deprecations) spdlog::warn("{}", note);
  return core::Config::Resolve(raw, ExperimentSchema());
}

}  // namespace

Experiment LoadExperiment(const fs::path& path, const std::vector<std::string>& sets) {
  const core::Schema& schema = ExperimentSchema();
  core::RawConfig raw = core::LoadConfigFile(path, schema);
  for (const auto& set : sets) core::ApplySet(raw, set, schema);
  return ResolveExperiment(ResolveRaw(raw));
}

Experiment EnvOnlyExperiment(const std::string& env_name, const std::vector<std::string>& env_sets,
                             const std::string& obs) {
  const core::Schema& schema = ExperimentSchema();
  core::RawConfig raw;
  raw.file = "(command line)";
  core::ApplySet(raw, "experiment=envs", schema);
  core::ApplySet(raw, "method=random", schema);
  core::ApplySet(raw, "env.name=" + env_name, schema);
  core::ApplySet(raw, "env.obs=" + obs, schema);
  for (const auto& s : env_sets)
    core::ApplySet(raw, s.rfind("env.", 0) == 0 ? s : "env." + s, schema);
  return ResolveExperiment(ResolveRaw(raw));
}

Experiment ResolveExperiment(core::Config config) {
  Experiment x;
  x.config = std::move(config);
  core::Config& c = x.config;

  // Names.
  x.method = c.Str("method");
  x.name = c.Str("experiment");
  if (x.name.empty()) {
    x.name = c.File().stem().string();
    c.Replace("experiment", x.name);
  }
  if (!ValidName(x.name)) {
    throw c.ErrorAt("experiment",
                    "expected a name of letters, digits, '_', '-' and '.', got '" + x.name + "'");
  }
  x.variant = c.Str("variant");
  if (x.variant.empty()) {
    x.variant = x.method;
    c.Replace("variant", x.variant);
  }
  if (!ValidName(x.variant)) {
    throw c.ErrorAt(
        "variant", "expected a name of letters, digits, '_', '-' and '.', got '" + x.variant + "'");
  }
  x.seed = static_cast<uint64_t>(c.Int("seed"));

  // Environment: keys that do not apply to the chosen env are refused when set, omitted when not.
  const env::EnvDescription* desc = env::FindEnv(c.Str("env.name"));
  MIRA_CHECK(desc != nullptr, "env.name passed the schema but is not registered");
  env::EnvParams p;
  p.name = desc->name;
  for (const env::ParamField& f : env::ParamFields()) {
    const std::string key = "env." + f.name;
    if (f.int_member != nullptr) {
      p.*f.int_member = static_cast<int>(c.Int(key));
    } else {
      p.*f.bool_member = c.Bool(key);
    }
  }
  std::string names;
  for (const auto& doc : desc->params) names += (names.empty() ? "" : ", ") + doc.name;
  for (const env::ParamField& f : env::ParamFields()) {
    const std::string key = "env." + f.name;
    if (desc->Reads(f.name)) continue;
    if (c.IsSet(key)) {
      throw c.ErrorAt(key, std::string("does not apply to env '") + desc->name +
                               "' (its parameters: " + names + ")");
    }
    c.Omit(key);
  }
  try {
    x.env = env::ResolveParams(p);
  } catch (const env::ParamError& e) {
    throw c.ErrorAt("env." + e.param(), e.what());
  }
  for (const env::ParamField& f : env::ParamFields()) {
    const std::string key = "env." + f.name;
    if (c.Omitted(key)) continue;
    if (f.int_member != nullptr) {
      c.Replace(key, int64_t{x.env.*f.int_member});
    } else {
      c.Replace(key, x.env.*f.bool_member);
    }
  }
  // A parameter renamed in this env's configs: its runs from before the rename keep their config
  // hash, so their checkpoints still load.
  for (const env::ParamDoc& doc : desc->params) {
    if (!doc.former_name.empty()) c.HashAs("env." + doc.name, "env." + doc.former_name);
  }

  // Observation mode.
  const std::string obs = c.Str("env.obs");
  if (obs == "auto") {
    x.obs = desc->obs_modes.front();
    c.Replace("env.obs", std::string(env::ObsModeName(x.obs)));
  } else {
    bool found = false;
    std::string supported;
    for (env::ObsMode m : desc->obs_modes) {
      supported += (supported.empty() ? "" : ", ") + std::string(env::ObsModeName(m));
      if (obs == env::ObsModeName(m)) {
        x.obs = m;
        found = true;
      }
    }
    if (!found) {
      throw c.ErrorAt("env.obs", "env '" + desc->name + "' has no '" + obs +
                                     "' observation (it offers: " + supported + ")");
    }
  }

  // Level seeds: training and unseen evaluation levels never overlap.
  x.train_levels = c.Levels("env.train_levels").seeds;
  x.unseen_levels = c.Levels("eval.unseen_levels").seeds;
  const std::set<uint64_t> train(x.train_levels.begin(), x.train_levels.end());
  std::vector<uint64_t> shared;
  for (uint64_t s : x.unseen_levels) {
    if (train.count(s)) shared.push_back(s);
  }
  if (!shared.empty()) {
    std::string list;
    for (size_t i = 0; i < shared.size() && i < 5; ++i)
      list += (i ? ", " : "") + std::to_string(shared[i]);
    if (shared.size() > 5) list += ", ...";
    throw c.ErrorAt("eval.unseen_levels",
                    std::to_string(shared.size()) + " level seed(s) also in env.train_levels (" +
                        list + "); unseen levels must be disjoint from training levels");
  }
  // Method sections: another method's keys are left out of the resolved config. When set they
  // are ignored with a warning, so one config serves several methods (`--set method=ppo`).
  // One line for all of them: a few keys by name, more by section ("shaping.* (16 keys)");
  // every key at debug level.
  std::vector<std::string> ignored;
  std::vector<std::pair<std::string, int>> by_section;
  const MethodInfo& method = DescribeMethod(x.method);
  for (const std::string& prefix : MethodSections()) {
    const auto& own = method.sections;
    if (std::find(own.begin(), own.end(), prefix) != own.end()) continue;
    int n = 0;
    for (const auto& spec : ExperimentSchema().Keys()) {
      if (spec.key.rfind(prefix, 0) != 0) continue;
      if (c.IsSet(spec.key)) {
        ignored.push_back(spec.key);
        ++n;
      }
      c.Omit(spec.key);
    }
    if (n > 0) by_section.emplace_back(prefix + "*", n);
  }
  if (!ignored.empty()) {
    std::string what;
    if (ignored.size() <= 4) {
      for (const std::string& k : ignored) what += (what.empty() ? "" : ", ") + k;
    } else {
      for (const auto& [prefix, n] : by_section) {
        what +=
            fmt::format("{}{} ({} key{})", what.empty() ? "" : ", ", prefix, n, n == 1 ? "" : "s");
      }
    }
    spdlog::warn("{}: method '{}' does not use {} (ignored)", c.File().string(), x.method, what);
    std::string all;
    for (const std::string& k : ignored) all += (all.empty() ? "" : ", ") + k;
    spdlog::debug("keys ignored for method '{}': {}", x.method, all);
  }
  if (!c.Omitted("llm.offline_queries") &&
      static_cast<uint64_t>(c.Int("llm.offline_queries")) > x.train_levels.size()) {
    spdlog::warn(
        "{}: llm.offline_queries {} is more than the {} training level(s); one question "
        "per level, {} in all",
        c.File().string(), c.Int("llm.offline_queries"), x.train_levels.size(),
        x.train_levels.size());
  }
  const int64_t batch = c.Int("train.batch_size");
  const int64_t num_envs = c.Int("env.num_envs");
  if (c.Str("train.batch_mode") == "fragments" && batch % num_envs != 0) {
    throw c.ErrorAt("train.batch_size", "fragments need a multiple of env.num_envs (" +
                                            std::to_string(num_envs) + "), got " +
                                            std::to_string(batch));
  }
  if (method.check != nullptr) method.check(c, x);
  ReadSections(x);
  return x;
}

fs::path DefaultRunDir(const Experiment& experiment, const fs::path& runs_root) {
  return runs_root / experiment.name / experiment.variant /
         ("seed" + std::to_string(experiment.seed));
}

}  // namespace mira::experiment
