// `method: sole_llm`, the LLM alone: for each level its plan (the plan prompt, once per level),
// executed by the skills under full observability, with no learning. When a step fails, or
// the plan ends before the task is done, the LLM is asked again from the current state with
// what went wrong, up to sole_llm.max_replans times per episode; after that the agent waits
// ("done") until the episode ends. It shows whether a task is LLM-solvable.
#include "mira/methods/baselines/sole_llm.h"

#include <spdlog/spdlog.h>

#include <map>

#include "mira/core/blob.h"
#include "mira/core/run_files.h"
#include "mira/env/text.h"
#include "mira/methods/baselines/level_planner.h"
#include "mira/methods/llm_columns.h"
#include "mira/methods/llm_setup.h"
#include "mira/methods/ppo_method.h"
#include "mira/methods/registry.h"

namespace mira::methods {

SoleLlmPlayer::SoleLlmPlayer(const experiment::Experiment& x, llm::Client& client, int num_envs)
    : probe_(MakeSkillEnv(x, "sole_llm")),
      planner_(x, client),
      step_cap_(x.skills.step_cap),
      max_replans_(x.sole_llm.max_replans),
      per_env_(num_envs) {}

const skills::Plan& SoleLlmPlayer::LevelPlan(uint64_t level) {
  auto it = plans_.find(level);
  if (it == plans_.end()) {
    probe_->Reset(level);
    std::optional<skills::Plan> plan = planner_.Ask(*probe_, {}, "");
    it = plans_.emplace(level, plan.value_or(skills::Plan{})).first;
  }
  return it->second;
}

void SoleLlmPlayer::StartEpisode(int i, uint64_t level, const env::MiniGridEnv& e) {
  PerEnv& p = per_env_[i];
  p.world.Reset();
  p.world.Observe(e, true);
  p.replans = 0;
  p.waiting = false;
  p.executor.Start(LevelPlan(level), p.world, step_cap_);
}

int SoleLlmPlayer::Act(int i, const env::MiniGridEnv& e) {
  PerEnv& p = per_env_[i];
  p.world.Observe(e, true);
  while (!p.waiting) {
    const skills::SkillStep step = p.executor.Step(e, p.world);
    if (step.status == skills::SkillStatus::kRunning) return step.action;
    if (p.replans >= max_replans_) {
      p.waiting = true;
      break;
    }
    // The step failed, or the plan ended with the task undone: ask again from here.
    ++p.replans;
    ++replans_;
    const skills::Plan& old = p.executor.GetPlan();
    std::string feedback;
    if (step.status == skills::SkillStatus::kFailed && p.executor.Active()) {
      feedback = "Step " + std::to_string(p.executor.CurrentStep() + 1) + " ('" +
                 skills::SkillText(old[p.executor.CurrentStep()]) + "') failed: " + step.why + ".";
    } else {
      feedback = "The plan was carried out but the task is not done.";
    }
    const std::optional<skills::Plan> plan = planner_.Ask(e, old, feedback);
    p.executor.Start(plan.value_or(skills::Plan{}), p.world, step_cap_);
    if (!plan) p.waiting = p.replans >= max_replans_;
  }
  return env::kDone;
}

void SoleLlmPlayer::Save(core::BlobWriter& w) const {
  w.U64(plans_.size());
  for (const auto& [level, plan] : plans_) {
    w.U64(level);
    skills::SavePlan(plan, w);
  }
  w.U32(static_cast<uint32_t>(per_env_.size()));
  for (const PerEnv& p : per_env_) {
    SaveWorld(p.world, w);
    p.executor.Save(w);
    w.I32(p.replans);
    w.U8(p.waiting ? 1 : 0);
  }
  w.U64(static_cast<uint64_t>(replans_));
}

void SoleLlmPlayer::Load(core::BlobReader& in) {
  const uint64_t n = in.U64();
  if (n > 100'000'000) in.Fail("implausible number of level plans");
  std::map<uint64_t, skills::Plan> plans;
  for (uint64_t k = 0; k < n; ++k) {
    const uint64_t level = in.U64();
    plans[level] = skills::LoadPlan(in);
  }
  if (in.U32() != per_env_.size()) in.Fail("Sole-LLM state for another number of envs");
  std::vector<PerEnv> per_env(per_env_.size());
  for (PerEnv& p : per_env) {
    p.world = LoadWorld(in);
    p.executor.Load(in);
    p.replans = in.I32();
    p.waiting = in.U8() != 0;
  }
  replans_ = static_cast<int64_t>(in.U64());
  plans_ = std::move(plans);
  per_env_ = std::move(per_env);
}

namespace {

constexpr std::string_view kSoleLlmStateMagic = "miraSLL1";
constexpr uint32_t kSoleLlmStateVersion = 1;

class SoleLlmMethod final : public Method {
 public:
  explicit SoleLlmMethod(const experiment::Experiment& x)
      : envs_(MakeVecEnv(x)),
        client_(MakeLlmClient(x)),
        player_(x, *client_, envs_.NumEnvs()),
        batch_(x.train.batch_size),
        actions_(envs_.NumEnvs()) {
    envs_.ResetAll();
  }

  std::vector<std::string> ExtraColumns() const override {
    std::vector<std::string> c = {"sole_llm/levels_planned", "sole_llm/replans"};
    for (const auto& name : LlmColumns()) c.push_back(name);
    return c;
  }

  void Begin(const core::RunFolder& run, bool resumed) override {
    client_->SetCallLog(run.LlmCalls());
    if (resumed) return;
    for (int i = 0; i < envs_.NumEnvs(); ++i) {
      player_.StartEpisode(i, envs_.CurrentLevels()[i], Env(i));
    }
  }

  int64_t Iterate(std::vector<env::Episode>& finished, IterationStats& stats) override {
    const int n = envs_.NumEnvs();
    int64_t steps = 0;
    while (steps < batch_) {
      for (int i = 0; i < n; ++i) actions_[i] = player_.Act(i, Env(i));
      envs_.Step(actions_);
      steps += n;
      const auto ends = envs_.Ends();
      for (int i = 0; i < n; ++i) {
        if (!ends[i].finished) continue;
        const env::EpisodeEnd& e = ends[i];
        finished.push_back(e.Record(i));
        player_.StartEpisode(i, envs_.CurrentLevels()[i], Env(i));
      }
    }
    stats.extra = {static_cast<double>(player_.LevelsPlanned()),
                   static_cast<double>(player_.Replans())};
    AppendLlmColumns(client_->Counters(), stats.extra);
    return steps;
  }

  std::string SaveState() const override {
    core::BlobWriter w(kSoleLlmStateMagic, kSoleLlmStateVersion);
    w.String(envs_.GetState().Serialize());
    SaveCounters(client_->Counters(), w);
    player_.Save(w);
    return w.Finish();
  }

  void LoadState(std::string_view blob) override {
    core::BlobReader in(blob, kSoleLlmStateMagic, kSoleLlmStateVersion, "Sole-LLM state");
    const env::VecEnvState envs = env::VecEnvState::Parse(in.String());
    const llm::ClientCounters counters = LoadCounters(in);
    player_.Load(in);
    in.ExpectEnd();
    envs_.SetState(envs);
    client_->Counters() = counters;
  }

 private:
  const env::MiniGridEnv& Env(int i) { return static_cast<const env::MiniGridEnv&>(envs_.At(i)); }

  env::VecEnv envs_;
  std::unique_ptr<llm::Client> client_;
  SoleLlmPlayer player_;
  int64_t batch_;
  std::vector<int> actions_;
};

}  // namespace

std::unique_ptr<Method> MakeSoleLlm(const experiment::Experiment& x) {
  return std::make_unique<SoleLlmMethod>(x);
}

std::vector<env::Episode> EvaluateSoleLlm(const experiment::Experiment& x,
                                          const std::vector<uint64_t>& levels, int episodes,
                                          const std::filesystem::path& call_log) {
  std::unique_ptr<llm::Client> client = MakeLlmClient(x);
  if (!call_log.empty()) client->SetCallLog(call_log);
  SoleLlmPlayer player(x, *client, 1);
  env::MiniGridEnv e(x.env);
  std::vector<env::Episode> out;
  for (int k = 0; k < episodes; ++k) {
    const uint64_t level = levels[static_cast<size_t>(k) % levels.size()];
    e.Reset(level);
    player.StartEpisode(0, level, e);
    env::Episode ep;
    ep.level = level;
    while (!e.Done()) {
      const env::StepResult r = e.Step(player.Act(0, e));
      ep.episode_return += r.reward;
      ++ep.length;
      ep.terminated = r.terminated;
      ep.truncated = r.truncated;
    }
    out.push_back(ep);
  }
  return out;
}

}  // namespace mira::methods
