// `method: llm_rs`, LLM plans as potential-based reward shaping (Bhambri et al. 2024): once per
// level the LLM plans over skills; the symbolic simulator verifies the plan and feeds the first
// failure back, up to llm_rs.verifier_rounds times. Φ(s) is the share of the verified plan's
// steps already done (in order), Φ = 0 at terminal states, and PPO learns from
// r + llm_rs.coef · (γ Φ(s') − Φ(s)) while rollout/ep_rew_mean stays the env's own return.
#include "mira/methods/baselines/llm_rs.h"

#include <spdlog/spdlog.h>

#include <functional>
#include <map>

#include "mira/core/blob.h"
#include "mira/core/run_files.h"
#include "mira/methods/baselines/level_planner.h"
#include "mira/methods/llm_columns.h"
#include "mira/methods/llm_setup.h"
#include "mira/methods/ppo_method.h"
#include "mira/methods/registry.h"

namespace mira::methods {
namespace {

constexpr std::string_view kLlmRsStateMagic = "miraLRS1";
constexpr uint32_t kLlmRsStateVersion = 1;

// What LLM-RS knows of a level: its plan (possibly empty: Φ stays 0).
struct LevelPlan {
  skills::Plan plan;
  bool verified = false;
  int questions = 0;
};

class LlmRsMethod final : public Method {
 public:
  explicit LlmRsMethod(const experiment::Experiment& x)
      : probe_(MakeSkillEnv(x, "llm_rs")),
        envs_(MakeVecEnv(x)),
        agent_(PpoOptionsFrom(x), ModelSpec(x), envs_, x.seed),
        client_(MakeLlmClient(x)),
        planner_(x, *client_),
        rounds_(x.llm_rs.verifier_rounds),
        step_cap_(x.skills.step_cap),
        shaper_(envs_, x.ppo.gamma, x.llm_rs.coef,
                [this](uint64_t level) -> const skills::Plan& { return PlanFor(level); }) {}

  std::vector<std::string> ExtraColumns() const override {
    std::vector<std::string> c = {"llm_rs/levels_planned", "llm_rs/plans_verified",
                                  "llm_rs/shaping_mean"};
    for (const auto& name : LlmColumns()) c.push_back(name);
    return c;
  }

  void Begin(const core::RunFolder& run, bool resumed) override {
    client_->SetCallLog(run.LlmCalls());
    if (!resumed) shaper_.StartAll();
  }

  int64_t Iterate(std::vector<env::Episode>& finished, IterationStats& stats) override {
    episodes_.clear();
    rl::IterationHooks hooks;
    hooks.rewards = &shaper_;
    const rl::PpoIterationStats s = agent_.Iterate(episodes_, hooks);
    finished.insert(finished.end(), episodes_.begin(), episodes_.end());
    FillPpoStats(s, stats);
    CheckFinite(s, agent_.Network());
    int verified = 0;
    for (const auto& [level, p] : plans_) verified += p.verified ? 1 : 0;
    stats.extra = {static_cast<double>(plans_.size()), static_cast<double>(verified),
                   shaper_.TakeMeanShaping()};
    AppendLlmColumns(client_->Counters(), stats.extra);
    return s.steps;
  }

  std::string SaveState() const override {
    core::BlobWriter w(kLlmRsStateMagic, kLlmRsStateVersion);
    w.String(agent_.SaveState());
    w.U32(static_cast<uint32_t>(plans_.size()));
    for (const auto& [level, p] : plans_) {
      w.U64(level);
      skills::SavePlan(p.plan, w);
      w.U8(p.verified ? 1 : 0);
      w.I32(p.questions);
    }
    SaveCounters(client_->Counters(), w);
    shaper_.Save(w);
    return w.Finish();
  }

  void LoadState(std::string_view blob) override {
    core::BlobReader in(blob, kLlmRsStateMagic, kLlmRsStateVersion, "LLM-RS state");
    const std::string agent = in.String();
    const uint32_t n = in.U32();
    if (n > 100'000'000) in.Fail("implausible number of level plans");
    std::map<uint64_t, LevelPlan> plans;
    for (uint32_t k = 0; k < n; ++k) {
      const uint64_t level = in.U64();
      LevelPlan p;
      p.plan = skills::LoadPlan(in);
      p.verified = in.U8() != 0;
      p.questions = in.I32();
      plans[level] = std::move(p);
    }
    const llm::ClientCounters counters = LoadCounters(in);
    agent_.LoadState(agent);
    plans_ = std::move(plans);
    client_->Counters() = counters;
    shaper_.Load(in);
    in.ExpectEnd();
  }

  const nn::ActorCritic* Policy() const override { return &agent_.Network(); }

 private:
  // The level's plan, asked (with verification) the first time the level is met.
  const skills::Plan& PlanFor(uint64_t level) {
    auto it = plans_.find(level);
    if (it == plans_.end()) {
      probe_->Reset(level);
      const LevelPlanner::Verified v = planner_.AskVerified(*probe_, rounds_, step_cap_);
      LevelPlan p{v.plan, v.ok, v.questions};
      if (!v.ok) {
        spdlog::debug("llm_rs: level {}: no verified plan after {} question(s); using {} step(s)",
                      level, v.questions, v.plan.size());
      }
      it = plans_.emplace(level, std::move(p)).first;
    }
    return it->second.plan;
  }

  std::unique_ptr<env::MiniGridEnv> probe_;
  env::VecEnv envs_;
  rl::PpoAgent agent_;
  std::unique_ptr<llm::Client> client_;
  LevelPlanner planner_;
  int rounds_;
  int step_cap_;
  std::map<uint64_t, LevelPlan> plans_;  // node-stable: the shaper keeps pointers to plans
  PotentialShaper shaper_;
  std::vector<env::Episode> episodes_;
};

}  // namespace

std::unique_ptr<Method> MakeLlmRs(const experiment::Experiment& x) {
  return std::make_unique<LlmRsMethod>(x);
}

}  // namespace mira::methods
