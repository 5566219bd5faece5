// The typed sections of an experiment config: one struct per config section, one member per key,
// read once from the resolved config where the schema declares the key (experiment.cpp binds
// every key to its member there). Methods and the run loop read these members, never a key by
// its string, so a misspelt key does not compile. Defaults and ranges live in the schema only;
// a key left out of a resolved config (another method's section) holds its schema default.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "mira/llm/cache.h"
#include "mira/llm/client.h"
#include "mira/llm/injection.h"
#include "mira/llm/openai.h"
#include "mira/memory/graph.h"
#include "mira/nn/actor_critic.h"
#include "mira/rl/ppo.h"
#include "mira/shaping/schedule.h"
#include "mira/shaping/utility.h"

namespace mira::experiment {

struct TrainSection {
  int64_t total_frames = 0;
  int64_t batch_size = 0;
  rl::BatchMode batch_mode = rl::BatchMode::kCompleteEpisodes;
  int64_t checkpoint_every = 0;
  bool tensorboard = false;
  int64_t stats_window = 0;
};

enum class LrScheduleKind { kConstant, kLinear };

struct PpoSection {
  double learning_rate = 0.0;
  LrScheduleKind lr_schedule = LrScheduleKind::kConstant;
  double lr_final = 0.0;
  double adam_eps = 0.0;
  int minibatch_size = 0;
  int epochs = 0;
  double entropy_coef = 0.0;
  double gamma = 0.0;
  double gae_lambda = 0.0;
  double clip = 0.0;
  double value_coef = 0.0;
  double value_clip = 0.0;
  double kl_coef = 0.0;
  double kl_target = 0.0;
  double kl_stop = 0.0;
  double max_grad_norm = 0.0;
  double grad_spike_clip = 0.0;
  int grad_spike_window = 0;
  bool normalize_advantages = false;
};

struct ModelSection {
  std::vector<int64_t> conv_channels;
  int rgb_tile_channels = 0;
  std::vector<int64_t> mlp_hidden;
  bool use_direction = false;
  int head_hidden = 0;
  bool shared_trunk = false;
  nn::ActorCriticSpec::Init init = nn::ActorCriticSpec::Init::kOrthogonal;
};

// memory.agent_segments: the agent phases offered to the graph.
enum class AgentSegments { kSuccessful, kCompleted, kOff };

struct MemorySection {
  // memory.init as a path: relative to the config file that set it (a --set value: to the
  // working folder); empty = an empty graph.
  std::filesystem::path init;
  int oracle_from_stage = -1;
  memory::Frame frame = memory::Frame::kTarget;
  int64_t prune_window = 0;
  int64_t max_nodes = 0;
  memory::Graph::TargetClock prune_clock = memory::Graph::TargetClock::kStage;
  double delta_c = 0.0;
  AgentSegments agent_segments = AgentSegments::kSuccessful;
  double agent_min_r_hat = 0.0;
  double validate_fraction = 0.0;
  int64_t snapshot_every = 0;
};

// shaping.order: where Ã = ηA + ξU sits against advantage normalisation.
enum class ShapingOrder { kAfterNormalisation, kBeforeNormalisation };
// shaping.goal_tokens: what Goal Alignment ρ compares.
enum class GoalTokens { kEntityPhase, kEntityColourPhase };

struct ShapingSection {
  shaping::Schedule xi, eta;
  double delta = 0.0;
  ShapingOrder order = ShapingOrder::kAfterNormalisation;
  double adv_floor = 0.0;
  double sim_high = 0.0;
  double sim_mid = 0.0;
  double sim_low = 0.0;
  shaping::Alignment alignment = shaping::Alignment::kUnfold;
  GoalTokens goal_tokens = GoalTokens::kEntityPhase;
};

enum class ProviderKind { kSimulated, kOpenAi, kReplay };

struct LlmSection {
  ProviderKind provider = ProviderKind::kSimulated;
  ProviderKind replay_of = ProviderKind::kSimulated;  // kSimulated or kOpenAi
  std::string base_url;
  std::string api_key_env;
  bool api_key_env_set = false;  // the config names llm.api_key_env (then it must be set)
  llm::TokenLimitField token_limit_field = llm::TokenLimitField::kAuto;
  double connect_timeout_s = 0.0;
  double timeout_s = 0.0;
  int max_retries = 0;
  std::string profile;
  double wrong_action_rate = -1.0;
  double hallucination_rate = -1.0;
  bool confident = true;
  double latency_ms = 0.0;
  uint64_t teacher_seed = 0;
  std::string model;
  double temperature = 0.0;
  int max_tokens = 0;
  int samples = 0;
  llm::LogprobsMode logprobs = llm::LogprobsMode::kAuto;
  bool screening = true;
  double tau = 0.0;
  llm::ConfidenceUnit confidence_unit = llm::ConfidenceUnit::kCompletion;
  double agreement = 0.0;
  std::string cache_dir;
  llm::CacheMode cache_mode = llm::CacheMode::kReadWrite;
  bool miss_is_error = false;  // llm.on_miss: error
  int64_t offline_queries = 0;
  std::string offline_prompt;
  int64_t online_budget = 0;
  bool trigger_per_stage = true;  // llm.online_trigger_scope: phase (false: episode)
  int64_t online_trigger = 0;
  int64_t online_cooldown = 0;
  double online_min_xi = 0.0;
  int online_views = 0;
  std::string online_prompt;
  double switch_at = 1.0;
  std::string switch_profile;
  bool switch_screening = false;
  double switch_wrong_action_rate = -1.0;
  bool switch_confident = true;
  llm::InjectionOptions::Scope injection_scope = llm::InjectionOptions::Scope::kSituation;
  bool injection_in_loss = true;
  double injection_penalty = 0.0;
  double injection_cap = 0.0;
  int injection_steps = 0;
  double injection_half_life = 0.0;
  std::string plan_prompt;
  std::string teach_prompt;
};

// The baselines' sections.
struct SkillsSection {
  int step_cap = 0;
};
struct HrlSection {
  int option_steps = 0;
  bool primitive_actions = false;
};
struct SoleLlmSection {
  int max_replans = 0;
};
struct LlmRsSection {
  int verifier_rounds = 0;
  double coef = 0.0;
};
struct Llm4TeachSection {
  int samples = 0;
  double lambda_start = 0.0;
  double lambda_decay = 0.0;
  double lambda_floor = 0.0;
  int64_t lambda_stop = 0;
  bool memory = true;
};

struct EvalSection {
  int episodes = 0;
  bool greedy = false;
};

}  // namespace mira::experiment
