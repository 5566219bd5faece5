#include "mira/experiment/experiment.h"

#include <spdlog/spdlog.h>

#include <algorithm>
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

core::Schema BuildSchema() {
  std::vector<std::string> env_names;
  for (const auto& e : env::ListEnvs()) env_names.push_back(e.name);
  core::Schema s;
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
  s.Int("train.total_frames", 100000, Range{1.0, 1e12}, "Environment steps to train for");
  s.Int("train.batch_size", 1024, Range{1.0, 1e8},
        "Environment steps collected per iteration (the paper's batch size)");
  s.Enum("train.batch_mode", "complete_episodes", {"complete_episodes", "fragments"},
         "complete_episodes: envs finish their episodes once batch_size steps are in (RLlib); "
         "fragments: batch_size / num_envs steps per env");
  s.Int("train.checkpoint_every", 10, Range{0.0, 1e9},
        "Iterations between checkpoints (0 = only at the end)");
  s.Bool("train.tensorboard", true,
         "Also write progress.csv's scalars as TensorBoard event files in the run's tb/");
  s.Int("train.stats_window", 100, Range{1.0, 1e6},
        "Finished episodes averaged in the rollout/* columns (as Stable-Baselines3)");
  // PPO (the paper's Reproducibility tables; RLlib's PPOConfig defaults elsewhere).
  const Range positive{0.0, std::nullopt, true};
  const Range non_negative{0.0, std::nullopt};
  const Range unit{0.0, 1.0};
  s.Float("ppo.learning_rate", 2.5e-4, positive, "Adam step size (the paper's learning rate)");
  s.Enum("ppo.lr_schedule", "constant", {"constant", "linear"},
         "constant, or linear decay to ppo.lr_final over the run");
  s.Float("ppo.lr_final", 0.0, non_negative, "Final learning rate of the linear schedule");
  s.Float("ppo.adam_eps", 1e-8, positive, "Adam epsilon");
  s.Int("ppo.minibatch_size", 64, Range{1.0, 1e7}, "Samples per SGD minibatch");
  s.Int("ppo.epochs", 4, Range{1.0, 1000.0}, "Passes over each batch");
  s.Float("ppo.entropy_coef", 0.01, non_negative, "Entropy bonus coefficient");
  s.Float("ppo.gamma", 0.99, unit, "Discount factor");
  s.Float("ppo.gae_lambda", 0.95, unit, "GAE lambda");
  s.Float("ppo.clip", 0.3, Range{0.0, 1.0, true}, "Surrogate ratio clip (RLlib default 0.3)");
  s.Float("ppo.value_coef", 1.0, non_negative, "Value loss coefficient (RLlib default 1.0)");
  s.Float("ppo.value_clip", 0.0, non_negative,
          "Clip the value's change to +-value_clip (PPO2 style); 0 = off");
  s.Float("ppo.kl_coef", 0.2, non_negative,
          "Initial KL penalty coefficient, adapted towards kl_target (RLlib); 0 = no penalty");
  s.Float("ppo.kl_target", 0.01, positive, "KL the adaptive penalty aims for");
  s.Float("ppo.kl_stop", 0.0, non_negative,
          "Stop an iteration's epochs once a minibatch's KL exceeds this; 0 = off");
  s.Float("ppo.max_grad_norm", 0.0, non_negative, "Global gradient-norm clip; 0 = off");
  s.Bool("ppo.normalize_advantages", true, "Standardise advantages over each batch");
  // Network.
  s.IntList("model.conv_channels", {16, 32, 64}, Range{1.0, 1024.0},
            "Channels of the 2x2 convolutions (symbolic and RGB encoders)");
  s.Int("model.rgb_tile_channels", 16, Range{1.0, 1024.0},
        "Channels of the RGB encoder's first 8x8/stride-8 convolution (one output per tile)");
  s.IntList("model.mlp_hidden", {64}, Range{1.0, 4096.0},
            "Hidden widths of the state-index (FrozenLake) encoder");
  s.Bool("model.use_direction", true, "Join the agent's direction (one-hot) to the features");
  s.Int("model.head_hidden", 64, Range{1.0, 4096.0}, "Width of the tanh actor and critic layers");
  s.Bool("model.shared_trunk", false, "One hidden layer shared by actor and critic");
  s.Enum("model.init", "orthogonal", {"orthogonal", "torch_ac"},
         "Parameter init: orthogonal with PPO gains, or the Python MiniGrid reference's "
         "(torch-ac: unit-norm Gaussian Linear rows, PyTorch's default conv init)");
  // MIRA: the memory graph.
  s.String("memory.init", "",
           "Graph file the memory starts from (offline prior; relative to the config file); \"\" "
           "= an empty graph");
  s.Int("memory.oracle_from_stage", -1, Range{-1.0, 100.0},
        "Start from an oracle prior instead (the env's shortest plans on the training levels, "
        "segments from this plan stage on; DoorKey 2 = after the key); -1 = off");
  s.Enum("memory.frame", "target", {"target", "level"},
         "Where segments' cells are measured from: target = relative to their phase's target "
         "(key, door, goal), so a segment guides every level with that phase; level = the level's "
         "own cells, guiding only the level it was recorded on");
  s.Int("memory.prune_window", 100, Range{0.0, 1e9},
        "W: episodes (on a segment's own level, or every episode for target-frame segments) "
        "without a contribution before it is pruned; 0 = never");
  s.Int("memory.max_nodes", 0, Range{0.0, 1e9},
        "Cap on segments (lowest c*r_hat evicted first); 0 = no cap");
  s.Enum("memory.prune_clock", "stage", {"stage", "episode"},
         "The episodes a target-frame segment's prune window counts: those that reached its "
         "plan stage (where it could have been used), or every episode (the earlier rule, which "
         "pruned a prior segment for a stage the agent had not reached yet)");
  s.Float("memory.delta_c", 0.1, Range{0.0, 1.0}, "Confidence an agent re-validation adds");
  s.Enum("memory.agent_segments", "successful", {"successful", "completed", "off"},
         "Agent segments offered to the graph: completed subgoal phases of successful episodes, "
         "of any finished episode, or none");
  s.Float("memory.agent_min_r_hat", 0.5, Range{0.0, 1.0},
          "Smallest r_hat of an agent segment offered to the graph");
  s.Float("memory.validate_fraction", 0.5, Range{0.0, 1.0},
          "An agent phase re-validates a node when this fraction of its aligned steps match the "
          "node's cell and action");
  s.Int("memory.snapshot_every", 10, Range{0.0, 1e9},
        "Iterations between graph snapshots in memory/ (0 = only at the end)");
  // MIRA: the shaped advantage.
  ScheduleKeys(s, "shaping.xi", "Utility weight xi", 0.25, 0.0);
  ScheduleKeys(s, "shaping.eta", "Advantage weight eta", 0.5, 1.0);
  s.Float("shaping.delta", 0.9, Range{0.0, 1.0, false, true},
          "delta < 1: xi <= delta * eta is checked at load and enforced while training");
  s.Enum("shaping.order", "after_normalisation", {"after_normalisation", "before_normalisation"},
         "Where the Ae = eta*A + xi*U step sits: after advantage normalisation (U scaled to the "
         "normalised A), or before it (U scaled to the raw A, then Ae normalised)");
  s.Float("shaping.adv_floor", 0.05, non_negative,
          "U is scaled by max(mean |A|, adv_floor) (Assumption 1b with a floor)");
  s.Float("shaping.sim_high", 1.0, Range{0.0, 1.0}, "Similarity: same cell, direction and action");
  s.Float("shaping.sim_mid", 0.7, Range{0.0, 1.0}, "Similarity: same cell and action");
  s.Float("shaping.sim_low", 0.4, Range{0.0, 1.0},
          "Similarity: otherwise, directions one turn apart (+-1 mod 4)");
  s.Enum("shaping.alignment", "unfold", {"unfold", "tail"},
         "How agent steps pair with a segment's: unfold = each step with the segment's step at "
         "its cell, as the run unfolds (credit partway along a segment); tail = the run's last n "
         "steps with the segment's last n (credit only where a run ends as the segment does)");
  s.Enum("shaping.goal_tokens", "entity_phase", {"entity_phase", "entity_colour_phase"},
         "Tokens goal alignment rho compares: entity and action phase (the paper's), or also "
         "the colour a subgoal names");
  // LLM guidance.
  s.Enum("llm.provider", "simulated", {"simulated", "openai", "replay"},
         "simulated: the built-in teacher (no network; a simulation, not a language model); "
         "openai: an OpenAI-compatible chat-completions server; replay: answers from "
         "llm.cache_dir only");
  s.Enum("llm.replay_of", "simulated", {"simulated", "openai"},
         "Replay: the provider whose cached answers are replayed");
  s.String("llm.base_url", "http://127.0.0.1:8000/v1",
           "openai: server base URL (OpenAI, vLLM, llama.cpp server, Ollama's /v1)");
  s.String("llm.api_key_env", "OPENAI_API_KEY",
           "openai: environment variable holding the API key (never a file; a loopback "
           "base_url needs none, unless the variable is named here: then it must be set)");
  s.Enum("llm.token_limit_field", "auto", {"auto", "max_tokens", "max_completion_tokens"},
         "openai: the request field of llm.max_tokens: auto = max_tokens (what local servers "
         "read), max_completion_tokens once the model refuses it (OpenAI's o-series)");
  s.Float("llm.connect_timeout_s", 10.0, Range{0.0, 3600.0, true}, "openai: connect timeout");
  s.Float("llm.timeout_s", 120.0, Range{0.0, 36000.0, true}, "openai: total request timeout");
  s.Int("llm.max_retries", 5, Range{0.0, 100.0},
        "openai: retries on 408/409/429/5xx and transport errors");
  s.Enum("llm.profile", "accurate_segmented",
         {"accurate_segmented", "full", "wasteful", "unreliable"},
         "Simulated teacher profile (see the README)");
  s.Float("llm.wrong_action_rate", -1.0, Range{-1.0, 1.0},
          "Simulated teacher: rate of wrong actions; -1 = the profile's");
  s.Float("llm.hallucination_rate", -1.0, Range{-1.0, 1.0},
          "Simulated teacher: rate of hallucinated segment starts; -1 = the profile's");
  s.Bool("llm.confident", true,
         "Simulated teacher: its errors carry high token probabilities (false: low)");
  s.Float("llm.latency_ms", 0.0, non_negative, "Simulated teacher: wait per request");
  s.Int("llm.teacher_seed", 0, Range{0.0, 9007199254740991.0}, "Simulated teacher's seed");
  s.String("llm.model", "", "Model name sent to the provider (part of the cache key)");
  s.Float("llm.temperature", 0.7, Range{0.0, 2.0},
          "Sampling temperature (k-sample agreement needs it above 0: at 0 identical samples "
          "agree, right or wrong)");
  s.Int("llm.max_tokens", 1024, Range{1.0, 1e6}, "Completion token limit");
  s.Int("llm.samples", 3, Range{1.0, 32.0}, "k: samples for agreement when log-probs are missing");
  s.Enum("llm.logprobs", "auto", {"auto", "on", "off"},
         "Token log-probabilities: auto (use them when the provider gives them), on, off "
         "(always k-sample agreement)");
  s.Bool("llm.screening", true, "Screen answers (off: the paper's no-screening ablation)");
  s.Float("llm.tau", 0.65, Range{0.0, 1.0}, "Geometric-mean token probability threshold");
  s.Enum("llm.confidence_unit", "completion", {"completion", "value"},
         "What a token-probability confidence is taken over: completion (the paper: the whole "
         "answer) or value (each quoted value, a plan step or an action, on its own; the "
         "answer's confidence is the lowest)");
  s.Float("llm.agreement", 2.0 / 3.0, Range{0.0, 1.0}, "k-sample agreement threshold");
  s.String("llm.cache_dir", "llm-cache",
           "Response cache folder (relative to the working folder), shared by runs");
  s.Enum("llm.cache_mode", "read_write", {"read_write", "read_only", "off"}, "Response cache use");
  s.Enum("llm.on_miss", "skip", {"skip", "error"},
         "Replay provider: a request not in the cache fails screening (skip) or stops the run");
  s.Int("llm.offline_queries", 0, Range{0.0, 1e6},
        "Offline prompts: one per training level, the first N of env.train_levels (MIRA's "
        "prior); 0 = none");
  s.String("llm.offline_prompt", "",
           "Offline prompt template file; \"\" = the built-in <env>.offline.v1.txt");
  s.Int("llm.online_budget", 0, Range{0.0, 1e6},
        "Online queries allowed over the run (the paper's 0 / 10 / 20); 0 = no online guidance");
  s.Enum("llm.online_trigger_scope", "phase", {"phase", "episode"},
         "What the online trigger counts: phase = per plan stage, consecutive failed episodes that "
         "ended in that stage with zero utility on its steps (the question is about that stage); "
         "episode = consecutive finished episodes with zero utility everywhere");
  s.Int("llm.online_trigger", 5, Range{1.0, 1e6},
        "Ask online after this many consecutive episodes of the trigger's kind");
  s.Int("llm.online_cooldown", 20, Range{0.0, 1e9}, "Episodes between online queries at least");
  s.Float("llm.online_min_xi", 0.05, non_negative, "No online query once xi is below this");
  s.Int("llm.online_views", 4, Range{1.0, 64.0},
        "Partial views an online prompt carries: the last ones of the stuck stage where its "
        "target was in view (phase trigger), or the episode's last steps");
  s.String("llm.online_prompt", "",
           "Online prompt template file; \"\" = the built-in <env>.online.v1.txt");
  s.Float("llm.switch_at", 1.0, Range{0.0, 1.0},
          "Training progress from which online questions go to another teacher (the paper's "
          "late switch, Q5): llm.switch_profile, screened as llm.switch_screening; 1 = never");
  s.Enum("llm.switch_profile", "unreliable",
         {"accurate_segmented", "full", "wasteful", "unreliable"},
         "Simulated teacher profile asked after llm.switch_at");
  s.Bool("llm.switch_screening", false, "Screening of the answers asked after llm.switch_at");
  s.Float("llm.switch_wrong_action_rate", -1.0, Range{-1.0, 1.0},
          "Rate of wrong answers of the teacher asked after llm.switch_at; -1 = its profile's "
          "(llm.wrong_action_rate sets the first teacher's only)");
  s.Bool("llm.switch_confident", true,
         "Whether the teacher asked after llm.switch_at gives its wrong parts high token "
         "probabilities (false: low ones, which token screening can catch; as llm.confident)");
  s.Enum("llm.injection_scope", "situation", {"situation", "all_envs"},
         "Soft logit injection acts on: situation = every env playing the asked level while in the "
         "asked plan stage, until it completes the stage, fading with llm.injection_half_life; "
         "all_envs = every env from the answer on, for llm.injection_steps steps or until its "
         "stage changes, the penalty times xi_t / xi_0");
  s.Bool("llm.injection_in_loss", true,
         "The injected bias is added to the learner's logits in the PPO loss too, so the ratios "
         "and the KL term do not distil it into the network (situation scope)");
  s.Float("llm.injection_penalty", 2.0, non_negative,
          "Soft logit injection: penalty on discouraged actions' logits");
  s.Float("llm.injection_cap", 3.0, non_negative, "Largest injection penalty");
  s.Int("llm.injection_steps", 0, Range{0.0, 1e6},
        "Steps an injection may bias per env and stage visit (all_envs: per answer); 0 = until "
        "the stage is completed");
  s.Float("llm.injection_half_life", 100000.0, non_negative,
          "Frames over which a situation injection's penalty halves; 0 = it never fades");
  s.String("llm.plan_prompt", "",
           "Plan prompt template file (sole_llm, llm_rs); \"\" = the built-in <env>.plan.v1.txt");
  s.String("llm.teach_prompt", "",
           "Next-skill prompt template file (llm4teach); \"\" = the built-in <env>.teach.v1.txt");
  // The baselines.
  s.Int("skills.step_cap", 100, Range{1.0, 1e6},
        "Actions a skill may take before it counts as failed");
  s.Int("hrl.option_steps", 64, Range{1.0, 1e6},
        "HRL: steps an option may take before the high-level policy decides again");
  s.Bool("hrl.primitive_actions", false,
         "HRL: the primitive actions are options too (one step each)");
  s.Int("sole_llm.max_replans", 3, Range{0.0, 1000.0},
        "Sole-LLM: questions again per episode when a plan step fails or the plan ends early");
  s.Int("llm_rs.verifier_rounds", 3, Range{0.0, 100.0},
        "LLM-RS: rounds of verifier feedback per level after the first plan");
  s.Float("llm_rs.coef", 1.0, non_negative,
          "LLM-RS: scale of the shaping reward gamma * phi(s') - phi(s)");
  s.Int("llm4teach.samples", 10, Range{1.0, 32.0},
        "LLM4Teach: samples per new observation sentence (their frequencies are the teacher's "
        "plan probabilities)");
  s.Float("llm4teach.lambda_start", 10.0, non_negative,
          "LLM4Teach: distillation weight at the first iteration");
  s.Float("llm4teach.lambda_decay", 0.005, non_negative,
          "LLM4Teach: decrease of the distillation weight per iteration");
  s.Float("llm4teach.lambda_floor", 0.1, non_negative,
          "LLM4Teach: lowest distillation weight while it is on");
  s.Int("llm4teach.lambda_stop", 3000, Range{0.0, 1e9},
        "LLM4Teach: iteration from which the teacher is no longer asked or distilled");
  s.Bool("llm4teach.memory", true,
         "LLM4Teach: the observation sentence covers everything seen this episode (false: the "
         "current view only)");
  // Evaluation.
  s.Int("eval.episodes", 100, Range{1.0, 1e7}, "Episodes per evaluation");
  s.Bool("eval.greedy", false, "Evaluate with the most likely action instead of sampling");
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

const core::Schema& ExperimentSchema() {
  static const core::Schema schema = BuildSchema();
  return schema;
}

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
  return x;
}

fs::path DefaultRunDir(const Experiment& experiment, const fs::path& runs_root) {
  return runs_root / experiment.name / experiment.variant /
         ("seed" + std::to_string(experiment.seed));
}

}  // namespace mira::experiment
