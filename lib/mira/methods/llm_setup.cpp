#include "mira/methods/llm_setup.h"

#include <algorithm>

#include "mira/core/error.h"
#include "mira/core/rng.h"
#include "mira/experiment/methods.h"
#include "mira/llm/cache.h"
#include "mira/llm/openai.h"
#include "mira/llm/replay.h"
#include "mira/llm/teacher.h"

namespace mira::methods {

llm::ClientOptions ClientOptionsFor(const experiment::Experiment& x) {
  const core::Config& c = x.config;
  llm::ClientOptions o;
  o.model = c.Str("llm.model");
  o.temperature = c.Float("llm.temperature");
  o.max_tokens = static_cast<int>(c.Int("llm.max_tokens"));
  o.samples = static_cast<int>(c.Int("llm.samples"));
  const std::string lp = c.Str("llm.logprobs");
  o.logprobs = lp == "on"    ? llm::LogprobsMode::kOn
               : lp == "off" ? llm::LogprobsMode::kOff
                             : llm::LogprobsMode::kAuto;
  o.screening = c.Bool("llm.screening");
  o.tau = c.Float("llm.tau");
  o.confidence_unit = c.Str("llm.confidence_unit") == "value" ? llm::ConfidenceUnit::kValue
                                                              : llm::ConfidenceUnit::kCompletion;
  o.agreement = c.Float("llm.agreement");
  o.miss_is_error = c.Str("llm.on_miss") == "error";
  return o;
}

llm::OpenAiOptions OpenAiOptionsFor(const experiment::Experiment& x) {
  const core::Config& c = x.config;
  llm::OpenAiOptions o;
  o.base_url = c.Str("llm.base_url");
  o.api_key_env = c.Str("llm.api_key_env");
  o.key_required = c.IsSet("llm.api_key_env");
  const std::string field = c.Str("llm.token_limit_field");
  o.token_limit_field = field == "max_tokens" ? llm::TokenLimitField::kMaxTokens
                        : field == "max_completion_tokens"
                            ? llm::TokenLimitField::kMaxCompletionTokens
                            : llm::TokenLimitField::kAuto;
  o.run_seed = x.seed;
  o.connect_timeout_s = c.Float("llm.connect_timeout_s");
  o.total_timeout_s = c.Float("llm.timeout_s");
  o.max_retries = static_cast<int>(c.Int("llm.max_retries"));
  o.seed = core::DeriveSeed(x.seed, "llm.retry_jitter");
  return o;
}

namespace {

llm::TeacherProfile ProfileFrom(const core::Config& c) {
  const auto profile = llm::MakeTeacherProfile(c.Str("llm.profile"));
  if (!profile) throw c.ErrorAt("llm.profile", "unknown profile");
  llm::TeacherProfile p = *profile;
  if (c.Float("llm.wrong_action_rate") >= 0) p.wrong_action_rate = c.Float("llm.wrong_action_rate");
  if (c.Float("llm.hallucination_rate") >= 0)
    p.hallucination_rate = c.Float("llm.hallucination_rate");
  p.confident = c.Bool("llm.confident");
  p.latency_ms = c.Float("llm.latency_ms");
  p.seed = static_cast<uint64_t>(c.Int("llm.teacher_seed"));
  return p;
}

// The provider llm.provider names; throws core::ConfigError (the key variable unset, ...).
std::unique_ptr<llm::Provider> MakeProvider(const experiment::Experiment& x) {
  const core::Config& c = x.config;
  const std::string name = c.Str("llm.provider");
  if (name == "simulated") return std::make_unique<llm::SimulatedTeacher>(ProfileFrom(c));
  if (name == "openai") {
    const llm::OpenAiOptions o = OpenAiOptionsFor(x);
    try {
      return std::make_unique<llm::OpenAiProvider>(o);
    } catch (const core::ConfigError& e) {
      throw c.ErrorAt("llm.api_key_env", e.what());
    }
  }
  // Replay answers what the named provider once answered: the same identity and sample seeds,
  // so the same keys.
  llm::ChatRequest probe;
  probe.model = c.Str("llm.model");
  const bool of_openai = c.Str("llm.replay_of") == "openai";
  const std::string identity =
      of_openai ? "openai:" + probe.model : llm::SimulatedTeacher(ProfileFrom(c)).Identity(probe);
  return std::make_unique<llm::ReplayProvider>(
      identity, of_openai ? std::optional<uint64_t>(x.seed) : std::nullopt);
}

// The cache the settings ask for (none with llm.cache_mode off), made and marked in read-write
// mode; refuses settings that cannot work, a folder that cannot be written named by its key.
std::optional<llm::ResponseCache> OpenCache(const core::Config& c) {
  const std::string mode = c.Str("llm.cache_mode");
  if (mode == "off") {
    if (c.Str("llm.provider") == "replay") {
      throw c.ErrorAt("llm.cache_mode", "the replay provider needs the cache");
    }
    return std::nullopt;
  }
  if (c.Str("llm.cache_dir").empty()) throw c.ErrorAt("llm.cache_dir", "an empty folder name");
  try {
    return std::optional<llm::ResponseCache>(
        std::in_place, c.Str("llm.cache_dir"),
        mode == "read_only" ? llm::CacheMode::kReadOnly : llm::CacheMode::kReadWrite);
  } catch (const core::RuntimeError& e) {
    throw c.ErrorAt("llm.cache_dir", std::string(e.what()) +
                                         " (give a folder mira can write, or llm.cache_mode: off)");
  }
}

}  // namespace

std::unique_ptr<llm::Client> MakeLlmClient(const experiment::Experiment& x) {
  const core::Config& c = x.config;
  std::optional<llm::ResponseCache> cache = OpenCache(c);
  std::unique_ptr<llm::Provider> provider = MakeProvider(x);
  const llm::ClientOptions o = ClientOptionsFor(x);
  return std::make_unique<llm::Client>(std::move(provider), std::move(cache), o);
}

namespace {

// llm.<kind>_prompt, or the env's built-in <kind> template.
llm::PromptTemplate TemplateFor(const experiment::Experiment& x, const std::string& kind) {
  const std::string key = "llm." + kind + "_prompt";
  const std::string file = x.config.Str(key);
  if (file.empty()) return llm::BuiltinTemplate(x.env.name, kind);
  try {
    return llm::LoadTemplate(file);
  } catch (const core::RuntimeError& e) {
    throw x.config.ErrorAt(key, e.what());
  }
}

}  // namespace

llm::PromptTemplate OfflineTemplate(const experiment::Experiment& x) {
  return TemplateFor(x, "offline");
}

llm::PromptTemplate OnlineTemplate(const experiment::Experiment& x) {
  return TemplateFor(x, "online");
}

llm::PromptTemplate PlanTemplate(const experiment::Experiment& x) { return TemplateFor(x, "plan"); }

llm::PromptTemplate TeachTemplate(const experiment::Experiment& x) {
  return TemplateFor(x, "teach");
}

std::vector<uint64_t> OfflineLevels(const experiment::Experiment& x) {
  const size_t n = std::min<size_t>(static_cast<size_t>(x.config.Int("llm.offline_queries")),
                                    x.train_levels.size());
  return std::vector<uint64_t>(x.train_levels.begin(), x.train_levels.begin() + n);
}

void CheckLlmSetup(const experiment::Experiment& x) {
  if (!experiment::AsksLlm(x)) return;
  (void)OpenCache(x.config);
  (void)MakeProvider(x);  // sends nothing: checks the key variable
  for (const char* kind : {"offline", "online", "plan", "teach"}) {
    if (!x.config.Str(std::string("llm.") + kind + "_prompt").empty()) (void)TemplateFor(x, kind);
  }
}

}  // namespace mira::methods
