// `method: llm4teach`, the LLM as a policy teacher (Zhou et al. 2023). At every step of data
// collection the agent's observation is abstracted into a sentence (what it has seen this
// episode and holds, skills::DescribeKnown); a sentence not met before is asked of the LLM with
// llm4teach.samples samples, whose frequencies become skill probabilities (memoised per
// sentence, and cached on disk like every answer). The skills turn them into a distribution over
// actions, and the student's loss adds λ_t times the cross-entropy to it, with
// λ_t = max(floor, start − decay·t) for iterations t < stop, then 0.
#include "mira/methods/baselines/llm4teach.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <map>

#include "mira/core/blob.h"
#include "mira/core/run_files.h"
#include "mira/llm/answer.h"
#include "mira/methods/baselines/level_planner.h"
#include "mira/methods/llm_columns.h"
#include "mira/methods/llm_setup.h"
#include "mira/methods/ppo_method.h"
#include "mira/methods/registry.h"

namespace mira::methods {
namespace {

constexpr std::string_view kLlm4TeachStateMagic = "miraL4T1";
constexpr uint32_t kLlm4TeachStateVersion = 1;

class Llm4TeachMethod final : public Method {
 public:
  explicit Llm4TeachMethod(const experiment::Experiment& x)
      : probe_(MakeSkillEnv(x, "llm4teach")),
        envs_(MakeVecEnv(x)),
        agent_(PpoOptionsFrom(x), ModelSpec(x), envs_, x.seed),
        client_(MakeLlmClient(x)),
        teacher_(envs_, *client_, TeachTemplate(x), x.llm4teach.samples, x.llm4teach.memory),
        start_(x.llm4teach.lambda_start),
        decay_(x.llm4teach.lambda_decay),
        floor_(x.llm4teach.lambda_floor),
        stop_(x.llm4teach.lambda_stop) {}

  std::vector<std::string> ExtraColumns() const override {
    std::vector<std::string> c = {"distill/lambda", "distill/loss", "distill/teacher_frac",
                                  "llm4teach/sentences"};
    for (const auto& name : LlmColumns()) c.push_back(name);
    return c;
  }

  void Begin(const core::RunFolder& run, bool) override { client_->SetCallLog(run.LlmCalls()); }

  int64_t Iterate(std::vector<env::Episode>& finished, IterationStats& stats) override {
    const double lambda = Lambda(iterations_);
    episodes_.clear();
    rl::IterationHooks hooks;
    // The teacher is asked while λ is on; afterwards the student learns alone.
    hooks.teacher = lambda > 0 ? &teacher_ : nullptr;
    hooks.distill_coef = lambda;
    const rl::PpoIterationStats s = agent_.Iterate(episodes_, hooks);
    ++iterations_;
    finished.insert(finished.end(), episodes_.begin(), episodes_.end());
    FillPpoStats(s, stats);
    CheckFinite(s, agent_.Network());
    stats.extra = {lambda, s.distill_loss, s.teacher_fraction,
                   static_cast<double>(teacher_.Sentences())};
    AppendLlmColumns(client_->Counters(), stats.extra);
    return s.steps;
  }

  std::string SaveState() const override {
    core::BlobWriter w(kLlm4TeachStateMagic, kLlm4TeachStateVersion);
    w.String(agent_.SaveState());
    w.U64(static_cast<uint64_t>(iterations_));
    SaveCounters(client_->Counters(), w);
    teacher_.Save(w);
    return w.Finish();
  }

  void LoadState(std::string_view blob) override {
    core::BlobReader in(blob, kLlm4TeachStateMagic, kLlm4TeachStateVersion, "LLM4Teach state");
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
  double Lambda(int64_t t) const { return DistillWeight(t, start_, decay_, floor_, stop_); }

  std::unique_ptr<env::MiniGridEnv> probe_;
  env::VecEnv envs_;
  rl::PpoAgent agent_;
  std::unique_ptr<llm::Client> client_;
  SkillTeacher teacher_;
  double start_, decay_, floor_;
  int64_t stop_;
  int64_t iterations_ = 0;
  std::vector<env::Episode> episodes_;
};

}  // namespace

double DistillWeight(int64_t t, double start, double decay, double floor, int64_t stop) {
  if (t >= stop) return 0.0;
  return std::max(floor, start - decay * static_cast<double>(t));
}

std::unique_ptr<Method> MakeLlm4Teach(const experiment::Experiment& x) {
  return std::make_unique<Llm4TeachMethod>(x);
}

}  // namespace mira::methods
