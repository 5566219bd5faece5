// Sole-LLM: the accurate simulated teacher's plans, executed by the skills, solve DoorKey-8x8 and
// Distracted DoorKey levels; with the unreliable teacher plans fail, the player asks again, and
// sole_llm.max_replans bounds the questions of every episode.
#include "mira/methods/baselines/sole_llm.h"

#include <catch2/catch.hpp>
#include <memory>
#include <string>
#include <vector>

#include "methods/baselines/baseline_util.h"
#include "mira/methods/llm_setup.h"

namespace mira::methods {
namespace {

std::vector<uint64_t> FirstLevels(int n) {
  std::vector<uint64_t> levels;
  for (int k = 0; k < n; ++k) levels.push_back(static_cast<uint64_t>(k));
  return levels;
}

// One episode per level with a SoleLlmPlayer of `x`: per episode its success, the questions it
// asked and the replans it made.
struct Played {
  std::vector<bool> success;
  std::vector<int64_t> questions, replans;
};

Played Play(const experiment::Experiment& x, const std::vector<uint64_t>& levels) {
  auto client = MakeLlmClient(x);
  SoleLlmPlayer player(x, *client, 1);
  env::MiniGridEnv e(x.env);
  Played out;
  for (uint64_t level : levels) {
    const int64_t asked = client->Counters().queries_online;
    const int64_t replans = player.Replans();
    e.Reset(level);
    player.StartEpisode(0, level, e);
    bool success = false;
    while (!e.Done()) {
      const env::StepResult r = e.Step(player.Act(0, e));
      success = r.terminated && r.reward > 0;
    }
    out.success.push_back(success);
    out.questions.push_back(client->Counters().queries_online - asked);
    out.replans.push_back(player.Replans() - replans);
  }
  CHECK(client->Counters().queries_offline == 0);
  return out;
}

}  // namespace

TEST_CASE(
    "Sole-LLM with the accurate teacher solves every DoorKey-8x8 and Distracted DoorKey level",
    "[baselines][sole_llm]") {
  for (const auto& [name, size] : {std::pair{"doorkey", 8}, {"distracted_doorkey", 0}}) {
    test::TempDir dir;
    const experiment::Experiment x =
        test::ExperimentFrom(dir, test::BaselineYaml("sole_llm", name, size));
    INFO(name);
    const std::vector<uint64_t> levels = FirstLevels(30);
    const std::vector<env::Episode> episodes = EvaluateSoleLlm(x, levels, 30, {});
    REQUIRE(episodes.size() == 30);
    int wins = 0;
    for (size_t k = 0; k < episodes.size(); ++k) {
      INFO("level " << episodes[k].level);
      CHECK(episodes[k].level == levels[k]);
      CHECK(episodes[k].Success());
      CHECK(episodes[k].episode_return > 0);
      wins += episodes[k].Success() ? 1 : 0;
    }
    CHECK(wins == 30);
    // One question per level, no replanning needed.
    const Played p = Play(x, levels);
    for (size_t k = 0; k < levels.size(); ++k) {
      CHECK(p.success[k]);
      CHECK(p.questions[k] == 1);
      CHECK(p.replans[k] == 0);
    }
  }
}

TEST_CASE("Sole-LLM replans failed plans of the unreliable teacher within sole_llm.max_replans",
          "[baselines][sole_llm]") {
  const std::vector<uint64_t> levels = FirstLevels(30);
  std::vector<Played> runs;
  for (const int budget : {0, 2}) {
    test::TempDir dir;
    const experiment::Experiment x = test::ExperimentFrom(
        dir, test::BaselineYaml("sole_llm", "doorkey", 8),
        {"llm.profile=unreliable", "sole_llm.max_replans=" + std::to_string(budget)});
    runs.push_back(Play(x, levels));
    const Played& p = runs.back();
    int64_t replans = 0;
    for (size_t k = 0; k < levels.size(); ++k) {
      INFO("budget " << budget << " level " << levels[k]);
      // The level's first plan plus at most `budget` questions again.
      CHECK(p.questions[k] >= 1);
      CHECK(p.questions[k] <= 1 + budget);
      CHECK(p.replans[k] <= budget);
      CHECK(p.questions[k] == 1 + p.replans[k]);
      replans += p.replans[k];
    }
    if (budget == 0) CHECK(replans == 0);
    if (budget > 0) CHECK(replans > 0);
  }
  // Some plans fail without replanning; replanning never loses a level that was won without.
  int lost = 0, recovered = 0;
  for (size_t k = 0; k < levels.size(); ++k) {
    lost += runs[0].success[k] ? 0 : 1;
    if (runs[0].success[k]) CHECK(runs[1].success[k]);
    recovered += !runs[0].success[k] && runs[1].success[k] ? 1 : 0;
  }
  CHECK(lost > 0);
  CHECK(recovered > 0);
}

}  // namespace mira::methods
