// `method: llm4teach`, the LLM as a policy teacher (Zhou et al. 2023). At every step of data
// collection the agent's observation is abstracted into a sentence (what it has seen this
// episode and holds, skills::DescribeKnown); a sentence not met before is asked of the LLM with
// llm4teach.samples samples, whose frequencies become skill probabilities (memoised per
// sentence, and cached on disk like every answer). The skills turn them into a distribution over
// actions, and the student's loss adds λ_t times the cross-entropy to it, with
// λ_t = max(floor, start − decay·t) for iterations t < stop, then 0.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <map>

#include "mira/core/blob.h"
#include "mira/llm/answer.h"
#include "mira/methods/baseline_parts.h"
#include "mira/methods/llm_setup.h"
#include "mira/methods/method_parts.h"

namespace mira::methods {
namespace {

constexpr std::string_view kStateMagic = "miraL4T1";
constexpr uint32_t kStateVersion = 1;

// Skill probabilities the LLM gave for one sentence (empty: screened out, no target).
using SkillMix = std::vector<std::pair<skills::Skill, double>>;

class SkillTeacher final : public rl::ActionTeacher {
 public:
  SkillTeacher(env::VecEnv& envs, llm::Client& client, llm::PromptTemplate prompt, int samples,
               bool memory)
      : envs_(envs),
        client_(client),
        prompt_(std::move(prompt)),
        samples_(samples),
        memory_(memory),
        worlds_(envs.NumEnvs()) {}

  bool Target(int i, std::span<float> probs) override {
    const auto& e = static_cast<const env::MiniGridEnv&>(envs_.At(i));
    skills::WorldModel& world = worlds_[i];
    if (envs_.EpisodeLengths()[i] == 0 || !memory_) world.Reset();
    world.Observe(e, false);
    const std::string sentence = skills::DescribeKnown(world, e);
    auto it = memo_.find(sentence);
    if (it == memo_.end()) it = memo_.emplace(sentence, Ask(sentence)).first;
    std::fill(probs.begin(), probs.end(), 0.0f);
    double total = 0.0;
    for (const auto& [skill, p] : it->second) {
      const skills::SkillStep step = skills::SkillAction(skill, e, world);
      if (step.status != skills::SkillStatus::kRunning) continue;
      probs[static_cast<size_t>(step.action)] += static_cast<float>(p);
      total += p;
    }
    if (total <= 0.0) return false;
    for (float& q : probs) q = static_cast<float>(q / total);
    return true;
  }

  size_t Sentences() const { return memo_.size(); }

  void Save(core::BlobWriter& w) const {
    w.U64(memo_.size());
    for (const auto& [sentence, mix] : memo_) {
      w.String(sentence);
      w.U32(static_cast<uint32_t>(mix.size()));
      for (const auto& [skill, p] : mix) {
        skills::SavePlan({skill}, w);
        w.F64(p);
      }
    }
    w.U32(static_cast<uint32_t>(worlds_.size()));
    for (const skills::WorldModel& world : worlds_) SaveWorld(world, w);
  }

  void Load(core::BlobReader& in) {
    const uint64_t n = in.U64();
    if (n > 100'000'000) in.Fail("implausible number of teacher sentences");
    std::map<std::string, SkillMix> memo;
    for (uint64_t k = 0; k < n; ++k) {
      std::string sentence = in.String();
      const uint32_t m = in.U32();
      if (m > 1024) in.Fail("implausible teacher answer");
      SkillMix mix;
      for (uint32_t j = 0; j < m; ++j) {
        const skills::Plan one = skills::LoadPlan(in);
        if (one.size() != 1) in.Fail("a teacher skill that is not one skill");
        const double p = in.F64();
        mix.emplace_back(one.front(), p);
      }
      memo.emplace(std::move(sentence), std::move(mix));
    }
    if (in.U32() != worlds_.size()) in.Fail("LLM4Teach state for another number of envs");
    std::vector<skills::WorldModel> worlds;
    for (size_t i = 0; i < worlds_.size(); ++i) worlds.push_back(LoadWorld(in));
    memo_ = std::move(memo);
    worlds_ = std::move(worlds);
  }

 private:
  SkillMix Ask(const std::string& sentence) {
    const std::string text = llm::Render(prompt_, {{"observation", sentence}});
    const std::vector<std::string> answers = client_.AskSamples(
        text, prompt_.hash, true, samples_, [](const std::string& t, std::string* why) {
          const auto skill = llm::ParseNextAnswer(t, why);
          return skill ? std::optional<std::string>(skills::SkillText(*skill)) : std::nullopt;
        });
    std::map<std::string, std::pair<skills::Skill, int>> votes;
    for (const std::string& a : answers) {
      const auto skill = llm::ParseNextAnswer(a, nullptr);
      if (!skill) continue;
      auto& v = votes[skills::SkillText(*skill)];
      v.first = *skill;
      ++v.second;
    }
    SkillMix mix;
    for (const auto& [text_of, v] : votes) {
      mix.emplace_back(v.first,
                       static_cast<double>(v.second) / static_cast<double>(answers.size()));
    }
    return mix;
  }

  env::VecEnv& envs_;
  llm::Client& client_;
  llm::PromptTemplate prompt_;
  int samples_;
  bool memory_;
  std::vector<skills::WorldModel> worlds_;
  std::map<std::string, SkillMix> memo_;
};

class Llm4TeachMethod final : public Method {
 public:
  explicit Llm4TeachMethod(const Experiment& x)
      : probe_(MakeSkillEnv(x, "llm4teach")),
        envs_(MakeVecEnv(x)),
        agent_(PpoOptionsFrom(x), ModelSpec(x), envs_, x.seed),
        client_(MakeLlmClient(x)),
        teacher_(envs_, *client_, TeachTemplate(x),
                 static_cast<int>(x.config.Int("llm4teach.samples")),
                 x.config.Bool("llm4teach.memory")),
        start_(x.config.Float("llm4teach.lambda_start")),
        decay_(x.config.Float("llm4teach.lambda_decay")),
        floor_(x.config.Float("llm4teach.lambda_floor")),
        stop_(x.config.Int("llm4teach.lambda_stop")) {}

  std::vector<std::string> ExtraColumns() const override {
    std::vector<std::string> c = {"distill/lambda", "distill/loss", "distill/teacher_frac",
                                  "llm4teach/sentences"};
    for (const auto& name : LlmColumns()) c.push_back(name);
    return c;
  }

  void Begin(const std::filesystem::path& run_dir, bool) override {
    client_->SetCallLog(run_dir / "llm" / "calls.jsonl");
  }

  int64_t Iterate(std::vector<EpisodeRecord>& finished, IterationStats& stats) override {
    const double lambda = Lambda(iterations_);
    episodes_.clear();
    rl::IterationHooks hooks;
    // The teacher is asked while λ is on; afterwards the student learns alone.
    hooks.teacher = lambda > 0 ? &teacher_ : nullptr;
    hooks.distill_coef = lambda;
    const rl::PpoIterationStats s = agent_.Iterate(episodes_, hooks);
    ++iterations_;
    for (const auto& e : episodes_) finished.push_back(Record(e));
    FillPpoStats(s, stats);
    CheckFinite(s, agent_.Network());
    stats.extra = {lambda, s.distill_loss, s.teacher_fraction,
                   static_cast<double>(teacher_.Sentences())};
    AppendLlmColumns(client_->Counters(), stats.extra);
    return s.steps;
  }

  std::string SaveState() const override {
    core::BlobWriter w(kStateMagic, kStateVersion);
    w.String(agent_.SaveState());
    w.U64(static_cast<uint64_t>(iterations_));
    SaveCounters(client_->Counters(), w);
    teacher_.Save(w);
    return w.Finish();
  }

  void LoadState(std::string_view blob) override {
    core::BlobReader in(blob, kStateMagic, kStateVersion, "LLM4Teach state");
    const std::string agent = in.String();
    const int64_t iterations = static_cast<int64_t>(in.U64());
    const llm::ClientCounters counters = LoadCounters(in);
    teacher_.Load(in);
    in.ExpectEnd();
    agent_.LoadState(agent);
    iterations_ = iterations;
    client_->Counters() = counters;
  }

  const nn::ActorCritic* Policy() const override { return &agent_.Network(); }

 private:
  double Lambda(int64_t t) const {
    if (t >= stop_) return 0.0;
    return std::max(floor_, start_ - decay_ * static_cast<double>(t));
  }

  std::unique_ptr<env::MiniGridEnv> probe_;
  env::VecEnv envs_;
  rl::PpoAgent agent_;
  std::unique_ptr<llm::Client> client_;
  SkillTeacher teacher_;
  double start_, decay_, floor_;
  int64_t stop_;
  int64_t iterations_ = 0;
  std::vector<rl::FinishedEpisode> episodes_;
};

}  // namespace

std::unique_ptr<Method> MakeLlm4Teach(const Experiment& x) {
  return std::make_unique<Llm4TeachMethod>(x);
}

}  // namespace mira::methods
