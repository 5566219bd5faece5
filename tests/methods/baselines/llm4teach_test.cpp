// LLM4Teach: the distillation weight's schedule with the published defaults; the SkillTeacher on
// a real VecEnv of DoorKey-5x5 against targets computed aside (the sentence from a world model
// of our own, the simulated teacher's k samples asked directly, each skill's action), one
// question per new sentence, a mixture under the unreliable teacher, and the memo surviving
// Save/Load.
#include "mira/methods/baselines/llm4teach.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <variant>
#include <vector>

#include "methods/baselines/baseline_util.h"
#include "mira/core/rng.h"
#include "mira/env/planner.h"
#include "mira/llm/answer.h"
#include "mira/llm/teacher.h"
#include "mira/methods/llm_setup.h"

namespace mira::methods {
namespace {

using env::MiniGridEnv;

double SchemaDefault(const std::string& key) {
  const core::KeySpec* spec = experiment::ExperimentSchema().Find(key);
  REQUIRE(spec != nullptr);
  REQUIRE(spec->value.has_value());
  if (const auto* i = std::get_if<int64_t>(&*spec->value)) return static_cast<double>(*i);
  return std::get<double>(*spec->value);
}

}  // namespace

TEST_CASE("LLM4Teach distillation weight decays to its floor and stops, published defaults",
          "[baselines][llm4teach]") {
  // The paper's defaults are the schema's.
  CHECK(SchemaDefault("llm4teach.lambda_start") == 10.0);
  CHECK(SchemaDefault("llm4teach.lambda_decay") == 0.005);
  CHECK(SchemaDefault("llm4teach.lambda_floor") == 0.1);
  CHECK(SchemaDefault("llm4teach.lambda_stop") == 3000.0);
  const auto w = [](int64_t t) { return DistillWeight(t, 10.0, 0.005, 0.1, 3000); };
  CHECK(w(0) == Approx(10.0));
  CHECK(w(100) == Approx(9.5));
  CHECK(w(1000) == Approx(5.0));
  CHECK(w(1980) == Approx(0.1));
  CHECK(w(2500) == Approx(0.1));  // 10 − 12.5 < floor
  CHECK(w(2999) == Approx(0.1));
  CHECK(w(3000) == 0.0);
  CHECK(w(100000) == 0.0);
  // Another schedule: the floor holds from where the line crosses it, stop wins over the floor.
  CHECK(DistillWeight(0, 1.0, 0.5, 0.2, 4) == Approx(1.0));
  CHECK(DistillWeight(1, 1.0, 0.5, 0.2, 4) == Approx(0.5));
  CHECK(DistillWeight(2, 1.0, 0.5, 0.2, 4) == Approx(0.2));
  CHECK(DistillWeight(3, 1.0, 0.5, 0.2, 4) == Approx(0.2));
  CHECK(DistillWeight(4, 1.0, 0.5, 0.2, 4) == 0.0);
  CHECK(DistillWeight(0, 1.0, 0.5, 0.2, 0) == 0.0);
}

namespace {

constexpr int kEnvs = 4;
constexpr int kSamples = 6;

// A SkillTeacher on DoorKey-5x5 with the simulated teacher of `profile`, and what it needs.
struct Teaching {
  Teaching(const std::string& profile, bool memory, uint64_t seed)
      : x(test::ExperimentFrom(dir, test::BaselineYaml("llm4teach", "doorkey", 5),
                               {"llm.profile=" + profile})),
        client(MakeLlmClient(x)),
        envs(x.env, env::ObsMode::kSymbolic, kEnvs, {0, 1, 2, 3, 4, 5}, seed),
        teacher(envs, *client, TeachTemplate(x), kSamples, memory) {
    envs.ResetAll();
  }
  test::TempDir dir;
  experiment::Experiment x;
  std::unique_ptr<llm::Client> client;
  env::VecEnv envs;
  SkillTeacher teacher;
};

// The target computed aside: the agent's sentence from our own world model, the simulated
// teacher's samples for it (asked directly), each sample's skill's action now, normalised.
class ReferenceTeacher {
 public:
  ReferenceTeacher(const experiment::Experiment& x, bool memory)
      : prompt_(TeachTemplate(x)),
        teacher_(*llm::MakeTeacherProfile(x.config.Str("llm.profile"))),
        memory_(memory),
        worlds_(kEnvs) {}

  // Env `i` starts an episode.
  void Start(int i) { worlds_[i].Reset(); }
  // The target for env `i` in state `e` (all zeros: none) and its sentence.
  std::vector<float> Target(int i, const MiniGridEnv& e, std::string& sentence) {
    if (!memory_) worlds_[i].Reset();
    worlds_[i].Observe(e, false);
    sentence = skills::DescribeKnown(worlds_[i], e);
    auto it = skills_.find(sentence);
    if (it == skills_.end()) {
      const std::string text = llm::Render(prompt_, {{"observation", sentence}});
      std::vector<skills::Skill> samples;
      for (int k = 0; k < kSamples; ++k) {
        const auto skill = llm::ParseNextAnswer(teacher_.Answer(text, k), nullptr);
        REQUIRE(skill.has_value());
        samples.push_back(*skill);
      }
      it = skills_.emplace(sentence, samples).first;
    }
    std::vector<double> p(env::kNumMiniGridActions, 0.0);
    double total = 0.0;
    for (const skills::Skill& s : it->second) {
      const skills::SkillStep step = skills::SkillAction(s, e, worlds_[i]);
      if (step.status != skills::SkillStatus::kRunning) continue;
      p[static_cast<size_t>(step.action)] += 1.0;
      total += 1.0;
    }
    std::vector<float> out(p.size(), 0.0f);
    for (size_t a = 0; a < p.size(); ++a) {
      out[a] = total > 0 ? static_cast<float>(p[a] / total) : 0.0f;
    }
    return out;
  }

 private:
  llm::PromptTemplate prompt_;
  llm::SimulatedTeacher teacher_;
  bool memory_;
  std::vector<skills::WorldModel> worlds_;
  std::map<std::string, std::vector<skills::Skill>> skills_;
};

// What a teaching run saw.
struct TeachLog {
  std::set<std::string> sentences;
  std::vector<std::vector<float>> targets;  // per step and env, zeros where none
  std::vector<std::vector<int>> actions;
  int with_target = 0, mixed = 0;
};

// Steps `t`'s envs `steps` times, asking the teacher for every env before each step (as PPO
// does) and checking its target against the reference. Actions: the env's own solution with
// some noise, or `replay`'s actions when given.
TeachLog Teach(Teaching& t, bool memory, int steps, uint64_t seed,
               const TeachLog* replay = nullptr) {
  ReferenceTeacher ref(t.x, memory);
  core::Rng rng(seed);
  TeachLog log;
  for (int i = 0; i < kEnvs; ++i) ref.Start(i);
  for (int step = 0; step < steps; ++step) {
    std::vector<int> actions(kEnvs);
    for (int i = 0; i < kEnvs; ++i) {
      const auto& e = static_cast<const MiniGridEnv&>(t.envs.At(i));
      std::vector<float> probs(env::kNumMiniGridActions, -1.0f);
      const bool has = t.teacher.Target(i, probs);
      std::string sentence;
      const std::vector<float> want = ref.Target(i, e, sentence);
      log.sentences.insert(sentence);
      INFO("step " << step << " env " << i << ": " << sentence);
      float sum = 0.0f;
      int nonzero = 0;
      for (float p : want) {
        sum += p;
        nonzero += p > 0 ? 1 : 0;
      }
      CHECK(has == (sum > 0));
      if (has) {
        float total = 0.0f;
        for (size_t a = 0; a < probs.size(); ++a) {
          CHECK(probs[a] == Approx(want[a]).margin(1e-6));
          total += probs[a];
        }
        CHECK(total == Approx(1.0f).margin(1e-5));
        ++log.with_target;
        log.mixed += nonzero >= 2 ? 1 : 0;
      }
      log.targets.push_back(has ? probs : std::vector<float>(probs.size(), 0.0f));
      if (replay) {
        actions[i] = replay->actions[step][i];
      } else {
        const auto plan = env::PlayPlan(e, 1);
        actions[i] = rng.UniformDouble() < 0.3 || plan.empty()
                         ? static_cast<int>(rng.UniformInt(0, env::kNumMiniGridActions))
                         : plan.front().action;
      }
    }
    log.actions.push_back(actions);
    t.envs.Step(actions);
    for (int i = 0; i < kEnvs; ++i) {
      if (t.envs.Ends()[i].finished) ref.Start(i);
    }
  }
  return log;
}

}  // namespace

TEST_CASE("LLM4Teach teacher targets follow the skills the accurate teacher names",
          "[baselines][llm4teach]") {
  for (const bool memory : {true, false}) {
    INFO("memory " << memory);
    Teaching t("accurate_segmented", memory, 3);
    const TeachLog log = Teach(t, memory, 200, 1);
    CHECK(log.with_target > 100);
    CHECK(log.mixed == 0);  // every sample names the same skill
    // One question per distinct sentence; every repeated state was answered from the memo.
    const auto& c = t.client->Counters();
    CHECK(c.queries_online == static_cast<int64_t>(log.sentences.size()));
    CHECK(c.queries_offline == 0);
    CHECK(c.completions == kSamples * c.queries_online);
    CHECK(t.teacher.Sentences() == log.sentences.size());
    CHECK(log.sentences.size() >= 3);
    CHECK(log.sentences.size() < 200 * kEnvs / 4);
  }
}

TEST_CASE("LLM4Teach teacher mixes actions under the unreliable teacher",
          "[baselines][llm4teach]") {
  Teaching t("unreliable", true, 3);
  const TeachLog log = Teach(t, true, 200, 1);
  CHECK(log.mixed > 0);
  CHECK(t.client->Counters().queries_online == static_cast<int64_t>(log.sentences.size()));
}

TEST_CASE("LLM4Teach teacher memo survives Save and Load with no new questions",
          "[baselines][llm4teach]") {
  Teaching a("unreliable", true, 7);
  const TeachLog first = Teach(a, true, 150, 2);
  core::BlobWriter w("testL4T1", 1);
  a.teacher.Save(w);
  const std::string blob = w.Finish();

  // A fresh client and envs from the same start: the loaded memo answers every sentence.
  Teaching b("unreliable", true, 7);
  core::BlobReader in(blob, "testL4T1", 1, "test teacher state");
  b.teacher.Load(in);
  in.ExpectEnd();
  CHECK(b.teacher.Sentences() == first.sentences.size());
  const TeachLog again = Teach(b, true, 150, 2, &first);
  CHECK(b.client->Counters().queries_online == 0);
  CHECK(b.client->Counters().completions == 0);
  CHECK(again.targets == first.targets);
}

}  // namespace mira::methods
