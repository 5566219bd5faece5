// LLM4Teach's teacher (method llm4teach, llm4teach.cpp): per env, what the agent has seen this
// episode and holds as a sentence; a new sentence is asked of the LLM with k samples, whose
// frequencies become skill probabilities (memoised per sentence); the skills turn them into a
// distribution over actions that the student is distilled towards.
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "mira/core/blob.h"
#include "mira/env/vec_env.h"
#include "mira/llm/answer.h"
#include "mira/llm/client.h"
#include "mira/llm/prompts.h"
#include "mira/methods/baselines/level_planner.h"
#include "mira/rl/ppo.h"
#include "mira/skills/plan.h"
#include "mira/skills/skills.h"

namespace mira::methods {

// The distillation weight at iteration t: max(floor, start − decay·t) while t < stop, then 0.
double DistillWeight(int64_t t, double start, double decay, double floor, int64_t stop);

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

}  // namespace mira::methods
