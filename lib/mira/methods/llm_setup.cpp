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

experiment::Experiment LateTeacher(const experiment::Experiment& x) {
  experiment::Experiment late = x;
  late.llm.profile = x.llm.switch_profile;
  late.llm.screening = x.llm.switch_screening;
  late.llm.confident = x.llm.switch_confident;
  late.llm.wrong_action_rate = x.llm.switch_wrong_action_rate;
  return late;
}

llm::ClientOptions ClientOptionsFor(const experiment::Experiment& x) {
  const experiment::LlmSection& l = x.llm;
  llm::ClientOptions o;
  o.model = l.model;
  o.temperature = l.temperature;
  o.max_tokens = l.max_tokens;
  o.samples = l.samples;
  o.logprobs = l.logprobs;
  o.screening = l.screening;
  o.tau = l.tau;
  o.confidence_unit = l.confidence_unit;
  o.agreement = l.agreement;
  o.miss_is_error = l.miss_is_error;
  return o;
}

llm::OpenAiOptions OpenAiOptionsFor(const experiment::Experiment& x) {
  const experiment::LlmSection& l = x.llm;
  llm::OpenAiOptions o;
  o.base_url = l.base_url;
  o.api_key_env = l.api_key_env;
  o.key_required = l.api_key_env_set;
  o.token_limit_field = l.token_limit_field;
  o.run_seed = x.seed;
  o.connect_timeout_s = l.connect_timeout_s;
  o.total_timeout_s = l.timeout_s;
  o.max_retries = l.max_retries;
  o.seed = core::DeriveSeed(x.seed, "llm.retry_jitter");
  return o;
}

namespace {

llm::TeacherProfile ProfileFrom(const experiment::Experiment& x) {
  const experiment::LlmSection& l = x.llm;
  const auto profile = llm::MakeTeacherProfile(l.profile);
  if (!profile) throw x.config.ErrorAt("llm.profile", "unknown profile");
  llm::TeacherProfile p = *profile;
  if (l.wrong_action_rate >= 0) p.wrong_action_rate = l.wrong_action_rate;
  if (l.hallucination_rate >= 0) p.hallucination_rate = l.hallucination_rate;
  p.confident = l.confident;
  p.latency_ms = l.latency_ms;
  p.seed = l.teacher_seed;
  return p;
}

// The provider llm.provider names; throws core::ConfigError (the key variable unset, ...).
std::unique_ptr<llm::Provider> MakeProvider(const experiment::Experiment& x) {
  const experiment::LlmSection& l = x.llm;
  switch (l.provider) {
    case experiment::ProviderKind::kSimulated:
      return std::make_unique<llm::SimulatedTeacher>(ProfileFrom(x));
    case experiment::ProviderKind::kOpenAi:
      try {
        return std::make_unique<llm::OpenAiProvider>(OpenAiOptionsFor(x));
      } catch (const core::ConfigError& e) {
        throw x.config.ErrorAt("llm.api_key_env", e.what());
      }
    case experiment::ProviderKind::kReplay: break;
  }
  // Replay answers what the named provider once answered: the same identity and sample seeds,
  // so the same keys.
  llm::ChatRequest probe;
  probe.model = l.model;
  const bool of_openai = l.replay_of == experiment::ProviderKind::kOpenAi;
  const std::string identity =
      of_openai ? "openai:" + probe.model : llm::SimulatedTeacher(ProfileFrom(x)).Identity(probe);
  return std::make_unique<llm::ReplayProvider>(
      identity, of_openai ? std::optional<uint64_t>(x.seed) : std::nullopt);
}

// The cache the settings ask for (none with llm.cache_mode off), made and marked in read-write
// mode; refuses settings that cannot work, a folder that cannot be written named by its key.
std::optional<llm::ResponseCache> OpenCache(const experiment::Experiment& x) {
  const experiment::LlmSection& l = x.llm;
  const core::Config& c = x.config;
  if (l.cache_mode == llm::CacheMode::kOff) {
    if (l.provider == experiment::ProviderKind::kReplay) {
      throw c.ErrorAt("llm.cache_mode", "the replay provider needs the cache");
    }
    return std::nullopt;
  }
  if (l.cache_dir.empty()) throw c.ErrorAt("llm.cache_dir", "an empty folder name");
  try {
    return std::optional<llm::ResponseCache>(std::in_place, l.cache_dir, l.cache_mode);
  } catch (const core::RuntimeError& e) {
    throw c.ErrorAt("llm.cache_dir", std::string(e.what()) +
                                         " (give a folder mira can write, or llm.cache_mode: off)");
  }
}

}  // namespace

std::unique_ptr<llm::Client> MakeLlmClient(const experiment::Experiment& x) {
  std::optional<llm::ResponseCache> cache = OpenCache(x);
  std::unique_ptr<llm::Provider> provider = MakeProvider(x);
  const llm::ClientOptions o = ClientOptionsFor(x);
  return std::make_unique<llm::Client>(std::move(provider), std::move(cache), o);
}

namespace {

// The prompt kinds with their template file (llm.<kind>_prompt).
struct PromptKind {
  const char* kind;
  std::string experiment::LlmSection::*file;
};
constexpr PromptKind kOfflinePrompt{"offline", &experiment::LlmSection::offline_prompt};
constexpr PromptKind kOnlinePrompt{"online", &experiment::LlmSection::online_prompt};
constexpr PromptKind kPlanPrompt{"plan", &experiment::LlmSection::plan_prompt};
constexpr PromptKind kTeachPrompt{"teach", &experiment::LlmSection::teach_prompt};

// llm.<kind>_prompt, or the env's built-in <kind> template.
llm::PromptTemplate TemplateFor(const experiment::Experiment& x, const PromptKind& k) {
  const std::string& file = x.llm.*k.file;
  if (file.empty()) return llm::BuiltinTemplate(x.env.name, k.kind);
  try {
    return llm::LoadTemplate(file);
  } catch (const core::RuntimeError& e) {
    throw x.config.ErrorAt(std::string("llm.") + k.kind + "_prompt", e.what());
  }
}

}  // namespace

llm::PromptTemplate OfflineTemplate(const experiment::Experiment& x) {
  return TemplateFor(x, kOfflinePrompt);
}

llm::PromptTemplate OnlineTemplate(const experiment::Experiment& x) {
  return TemplateFor(x, kOnlinePrompt);
}

llm::PromptTemplate PlanTemplate(const experiment::Experiment& x) {
  return TemplateFor(x, kPlanPrompt);
}

llm::PromptTemplate TeachTemplate(const experiment::Experiment& x) {
  return TemplateFor(x, kTeachPrompt);
}

std::vector<uint64_t> OfflineLevels(const experiment::Experiment& x) {
  const size_t n =
      std::min<size_t>(static_cast<size_t>(x.llm.offline_queries), x.train_levels.size());
  return std::vector<uint64_t>(x.train_levels.begin(), x.train_levels.begin() + n);
}

void CheckLlmSetup(const experiment::Experiment& x) {
  if (!experiment::AsksLlm(x)) return;
  (void)OpenCache(x);
  (void)MakeProvider(x);  // sends nothing: checks the key variable
  for (const PromptKind& k : {kOfflinePrompt, kOnlinePrompt, kPlanPrompt, kTeachPrompt}) {
    if (!(x.llm.*k.file).empty()) (void)TemplateFor(x, k);
  }
}

}  // namespace mira::methods
