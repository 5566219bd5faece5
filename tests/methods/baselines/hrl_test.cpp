// HRL's options: an OptionRunner's primitive, skill, capped and idle options on DoorKey-5x5; the
// OptionEnv over a real VecEnv against a reference that runs each env's option alone on a twin
// VecEnv (frames, rewards discounted within the option, episode ends with the env's own return
// and length, decisions per episode, env steps); its state round trip; and the options the
// simulated teacher's offline answers define.
#include "mira/methods/baselines/hrl.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "methods/baselines/baseline_util.h"
#include "mira/core/rng.h"
#include "mira/methods/llm_setup.h"
#include "mira/skills/plan.h"

namespace mira::methods {
namespace {

using env::MiniGridEnv;
using skills::Skill;
using skills::SkillKind;

const std::vector<Skill> kOptions = {
    {SkillKind::kExplore, 0, -1},
    {SkillKind::kPickup, env::kKey, -1},
    {SkillKind::kOpen, env::kDoor, -1},
    {SkillKind::kGoToGoal, env::kGoal, -1},
};
constexpr int kPickupKey = 1;
constexpr int kOpenDoor = 2;
const int kPrimitive = static_cast<int>(kOptions.size());  // option index of action 0

// The actions a SkillRunner (no cap of its own) takes for `skill` from `e`'s state on a copy,
// with full observability, until it is done or fails.
std::vector<int> SkillActions(const Skill& skill, const MiniGridEnv& e, int limit) {
  MiniGridEnv copy = e;
  skills::WorldModel world;
  world.Observe(copy, true);
  skills::SkillRunner runner;
  runner.Start(skill, world, limit);
  std::vector<int> actions;
  while (!copy.Done()) {
    const skills::SkillStep step = runner.Step(copy, world);
    if (step.status != skills::SkillStatus::kRunning) break;
    actions.push_back(step.action);
    copy.Step(step.action);
    world.Observe(copy, true);
  }
  return actions;
}

// Runs option `option` of an OptionRunner in `e` (full observability) to its end: its actions.
std::vector<int> RunOption(OptionRunner& runner, int option, MiniGridEnv& e) {
  skills::WorldModel world;
  world.Observe(e, true);
  runner.Start(option, world);
  std::vector<int> actions;
  for (int a = runner.Next(e, world); a >= 0; a = runner.Next(e, world)) {
    actions.push_back(a);
    REQUIRE(actions.size() < 1000);
    e.Step(a);
    world.Observe(e, true);
    if (e.Done()) break;
  }
  return actions;
}

}  // namespace

TEST_CASE("an HRL primitive option takes exactly one step", "[baselines][hrl]") {
  MiniGridEnv e = test::GridLevel(test::GridParams("doorkey", 5), 3);
  OptionRunner runner(&kOptions, 50);
  for (int a = 0; a < env::kNumMiniGridActions; ++a) {
    MiniGridEnv copy = e;
    CHECK(RunOption(runner, kPrimitive + a, copy) == std::vector<int>{a});
    CHECK(copy.StepCount() == 1);
    CHECK_FALSE(runner.Failed());
  }
}

TEST_CASE("an HRL skill option runs to the end of its skill or to the step cap",
          "[baselines][hrl]") {
  int capped = 0;
  for (uint64_t level = 0; level < 10; ++level) {
    const MiniGridEnv start = test::GridLevel(test::GridParams("doorkey", 5), level);
    const Skill pickup = kOptions[kPickupKey];
    const std::vector<int> full = SkillActions(pickup, start, 1000);
    INFO("level " << level);
    REQUIRE_FALSE(full.empty());
    // Uncapped: the skill's own actions, ending with the key in hand.
    MiniGridEnv e = start;
    OptionRunner runner(&kOptions, 1000);
    CHECK(RunOption(runner, kPickupKey, e) == full);
    CHECK(skills::SkillDone(pickup, e));
    CHECK_FALSE(runner.Failed());
    CHECK(e.StepCount() == static_cast<int>(full.size()));
    // Capped below the skill's length: exactly the cap's worth of its first actions.
    if (full.size() >= 2) {
      const int cap = static_cast<int>(full.size()) - 1;
      MiniGridEnv c = start;
      OptionRunner short_runner(&kOptions, cap);
      const std::vector<int> taken = RunOption(short_runner, kPickupKey, c);
      CHECK(taken == std::vector<int>(full.begin(), full.begin() + cap));
      CHECK_FALSE(skills::SkillDone(pickup, c));
      ++capped;
    }
    // Then, holding the key, opening the door runs its own skill to the open door.
    const std::vector<int> open = SkillActions(kOptions[kOpenDoor], e, 1000);
    CHECK(RunOption(runner, kOpenDoor, e) == open);
    CHECK(skills::SkillDone(kOptions[kOpenDoor], e));
  }
  CHECK(capped >= 8);
}

TEST_CASE("an HRL option that cannot act takes one done step", "[baselines][hrl]") {
  const MiniGridEnv start = test::GridLevel(test::GridParams("doorkey", 5), 2);
  // Done at once: picking up the key when it is already held.
  MiniGridEnv held = start;
  OptionRunner runner(&kOptions, 50);
  RunOption(runner, kPickupKey, held);
  REQUIRE(held.Carrying().type == env::kKey);
  const env::MiniGridState before = held.ExportState();
  CHECK(RunOption(runner, kPickupKey, held) == std::vector<int>{env::kDone});
  CHECK_FALSE(runner.Failed());
  env::MiniGridState after = held.ExportState();
  CHECK(after.step_count == before.step_count + 1);
  after.step_count = before.step_count;
  CHECK(after.cells == before.cells);
  CHECK(after.agent_pos == before.agent_pos);
  // Failed at once: going to a ball a DoorKey level does not have.
  const std::vector<Skill> ball = {{SkillKind::kGoTo, env::kBall, -1}};
  OptionRunner ball_runner(&ball, 50);
  MiniGridEnv e = start;
  CHECK(RunOption(ball_runner, 0, e) == std::vector<int>{env::kDone});
  CHECK(ball_runner.Failed());
  CHECK(e.StepCount() == 1);
}

namespace {

constexpr double kGamma = 0.9;
constexpr int kEnvs = 4;
constexpr int kCap = 6;

env::VecEnv MakeEnvs(uint64_t seed) {
  return env::VecEnv(test::GridParams("doorkey", 5, 40), env::ObsMode::kSymbolic, kEnvs,
                     {0, 1, 2, 3, 4, 5, 6, 7}, seed);
}

// What one env's option did, from the reference.
struct Outcome {
  int frames = 0;
  double reward = 0.0;
  env::EpisodeEnd end;
};

// Runs each env's option alone (the other envs idle) on its own VecEnv, keeping the agent's
// world, episode return and length by itself.
class ReferenceOptions {
 public:
  explicit ReferenceOptions(uint64_t seed) : envs_(MakeEnvs(seed)), worlds_(kEnvs) {
    envs_.ResetAll();
    for (int i = 0; i < kEnvs; ++i) {
      runners_.emplace_back(&kOptions, kCap);
      worlds_[i].Observe(Grid(i), false);
    }
  }
  Outcome Run(int i, int option) {
    Outcome o;
    if (option < 0) return o;
    runners_[i].Start(option, worlds_[i]);
    std::vector<int> actions(kEnvs, -1);
    double discount = 1.0;
    for (int a = runners_[i].Next(Grid(i), worlds_[i]); a >= 0;
         a = runners_[i].Next(Grid(i), worlds_[i])) {
      actions[i] = a;
      envs_.Step(actions);
      const double r = envs_.Rewards()[i];
      o.reward += discount * r;
      discount *= kGamma;
      ++o.frames;
      return_[i] += r;
      ++length_[i];
      if (envs_.Ends()[i].finished) {
        o.end = envs_.Ends()[i];
        CHECK(o.end.episode_return == Approx(return_[i]));
        CHECK(o.end.length == length_[i]);
        return_[i] = 0.0;
        length_[i] = 0;
        worlds_[i].Reset();
        worlds_[i].Observe(Grid(i), false);
        break;
      }
      worlds_[i].Observe(Grid(i), false);
    }
    return o;
  }
  const env::VecEnv& Envs() const { return envs_; }

 private:
  const MiniGridEnv& Grid(int i) { return static_cast<const MiniGridEnv&>(envs_.At(i)); }
  env::VecEnv envs_;
  std::vector<skills::WorldModel> worlds_;
  std::vector<OptionRunner> runners_;
  std::vector<double> return_ = std::vector<double>(kEnvs, 0.0);
  std::vector<int> length_ = std::vector<int>(kEnvs, 0);
};

// The high-level choices: mostly skills, some primitives, now and then an idle env.
std::vector<int> Choose(core::Rng& rng, int num_actions) {
  std::vector<int> actions(kEnvs);
  for (int& a : actions) {
    const double u = rng.UniformDouble();
    a = u < 0.05  ? -1
        : u < 0.8 ? static_cast<int>(rng.UniformInt(0, kPrimitive))
                  : static_cast<int>(rng.UniformInt(kPrimitive, num_actions));
  }
  return actions;
}

}  // namespace

TEST_CASE("HRL option env steps, rewards, ends and decisions match options run one by one",
          "[baselines][hrl]") {
  env::VecEnv inner = MakeEnvs(17);
  OptionEnv options(inner, kOptions, true, kCap, kGamma);
  REQUIRE(options.NumActions() == kPrimitive + env::kNumMiniGridActions);
  options.ResetAll();
  ReferenceOptions ref(17);
  core::Rng rng(5);
  std::vector<int> decisions(kEnvs, 0);
  int64_t frames_total = 0, finished_lengths = 0;
  int long_options = 0, ended_mid_option = 0, discounted_wins = 0, truncations = 0;
  for (int step = 0; step < 300; ++step) {
    const std::vector<int> actions = Choose(rng, options.NumActions());
    options.Step(actions);
    int64_t frames_now = 0, acted = 0;
    for (int i = 0; i < kEnvs; ++i) {
      const Outcome o = ref.Run(i, actions[i]);
      INFO("decision " << step << " env " << i << " option " << actions[i]);
      REQUIRE(options.StepFrames()[i] == o.frames);
      CHECK(options.Rewards()[i] == Approx(o.reward).margin(1e-12));
      const env::EpisodeEnd& end = options.Ends()[i];
      REQUIRE(end.finished == o.end.finished);
      if (actions[i] >= 0) ++acted;
      frames_now += o.frames;
      if (end.finished) {
        CHECK(end.terminated == o.end.terminated);
        CHECK(end.truncated == o.end.truncated);
        CHECK(end.episode_return == Approx(o.end.episode_return));
        CHECK(end.length == o.end.length);
        CHECK(end.level_seed == o.end.level_seed);
        finished_lengths += end.length;
        decisions[i] = 0;
        if (o.frames > 1) ++ended_mid_option;
        if (end.truncated) ++truncations;
        if (end.terminated && end.episode_return > 0 && o.frames > 1) {
          // The only reward is the last step's: discounted by γ^(k−1) within the option.
          CHECK(options.Rewards()[i] ==
                Approx(std::pow(kGamma, o.frames - 1) * end.episode_return).margin(1e-12));
          ++discounted_wins;
        }
      } else if (actions[i] >= 0) {
        ++decisions[i];
      }
      if (o.frames > 1) ++long_options;
      CHECK(options.EpisodeLengths()[i] == decisions[i]);
    }
    frames_total += frames_now;
    const auto a = inner.Obs();
    const auto b = ref.Envs().Obs();
    REQUIRE(std::equal(a.begin(), a.end(), b.begin(), b.end()));
    const OptionEnv::Counts c = options.TakeCounts();
    CHECK(c.decisions == acted);
    CHECK(c.frames == frames_now);
  }
  // Every env step the inner VecEnv took is an option's frame.
  int64_t in_progress = 0;
  for (int i = 0; i < kEnvs; ++i) in_progress += inner.EpisodeLengths()[i];
  CHECK(frames_total == finished_lengths + in_progress);
  CHECK(long_options > 0);
  CHECK(ended_mid_option > 0);
  CHECK(discounted_wins > 0);
  CHECK(truncations > 0);
}

TEST_CASE("HRL option env state round trip continues identically", "[baselines][hrl]") {
  env::VecEnv inner_a = MakeEnvs(23);
  OptionEnv a(inner_a, kOptions, true, kCap, kGamma);
  a.ResetAll();
  core::Rng rng(9);
  for (int step = 0; step < 37; ++step) a.Step(Choose(rng, a.NumActions()));

  env::VecEnv inner_b = MakeEnvs(4242);  // another seed: everything must come from the state
  OptionEnv b(inner_b, kOptions, true, kCap, kGamma);
  b.ResetAll();
  b.LoadState(a.SaveState());
  for (int i = 0; i < kEnvs; ++i) CHECK(b.EpisodeLengths()[i] == a.EpisodeLengths()[i]);
  int ends = 0;
  for (int step = 0; step < 80; ++step) {
    const std::vector<int> actions = Choose(rng, a.NumActions());
    a.Step(actions);
    b.Step(actions);
    INFO("decision " << step);
    REQUIRE(std::ranges::equal(a.Obs(), b.Obs()));
    REQUIRE(std::ranges::equal(a.StepFrames(), b.StepFrames()));
    REQUIRE(std::ranges::equal(a.Rewards(), b.Rewards()));
    REQUIRE(std::ranges::equal(a.EpisodeLengths(), b.EpisodeLengths()));
    REQUIRE(std::ranges::equal(a.CurrentLevels(), b.CurrentLevels()));
    for (int i = 0; i < kEnvs; ++i) {
      REQUIRE(a.Ends()[i].finished == b.Ends()[i].finished);
      REQUIRE(a.Ends()[i].episode_return == b.Ends()[i].episode_return);
      REQUIRE(a.Ends()[i].length == b.Ends()[i].length);
      ends += a.Ends()[i].finished ? 1 : 0;
    }
  }
  CHECK(ends > 0);
  CHECK(a.SaveState() == b.SaveState());
}

TEST_CASE("HRL options are explore and the levels' skills, coloured only where colour matters",
          "[baselines][hrl]") {
  // DoorKey's key and door change colour with the level: one colour-free option serves all.
  // RedBlueDoors' two doors are told apart by colour, GoToRedBall's ball is always red: those
  // options keep it (without, HRL on RedBlueDoors opened whichever door was nearer, never won).
  struct Case {
    const char* name;
    int size;
    bool coloured;
  };
  for (const Case& c : {Case{"doorkey", 5, false}, Case{"distracted_doorkey", 0, false},
                        Case{"redbluedoors", 6, true}, Case{"redball", 0, true}}) {
    test::TempDir dir;
    const experiment::Experiment x = test::ExperimentFrom(
        dir, test::BaselineYaml("hrl", c.name, c.size), {"llm.offline_queries=6"});
    auto client = MakeLlmClient(x);
    const std::vector<uint64_t> levels = OfflineLevels(x);
    REQUIRE(levels.size() == 6);
    const std::vector<Skill> options = OptionsFromLlm(x, *client, levels);
    INFO(c.name);
    CHECK(client->Counters().queries_offline == 6);
    CHECK(client->Counters().screened_out == 0);
    REQUIRE(options.size() >= 2);
    CHECK(options.front() == Skill{SkillKind::kExplore, 0, -1});
    for (size_t k = 0; k < options.size(); ++k) {
      INFO(skills::SkillText(options[k]));
      if (!c.coloured) CHECK(options[k].colour == -1);
      CHECK(std::count(options.begin(), options.end(), options[k]) == 1);
      if (k >= 2) CHECK(skills::SkillText(options[k - 1]) < skills::SkillText(options[k]));
      if (k >= 1) CHECK(options[k].kind != SkillKind::kExplore);
    }
    // Every step of every level's own shortest solution is an option.
    for (uint64_t level : levels) {
      const MiniGridEnv e = test::GridLevel(x.env, level);
      for (const Skill& s : skills::ShortestPlan(e)) {
        const Skill want = c.coloured ? s : skills::WithoutColour(s);
        INFO("level " << level << ": " << skills::SkillText(want));
        CHECK(std::find(options.begin(), options.end(), want) != options.end());
      }
    }
    if (std::string(c.name) == "redbluedoors") {
      const auto has = [&](const std::string& text) {
        return std::any_of(options.begin(), options.end(),
                           [&](const Skill& o) { return skills::SkillText(o) == text; });
      };
      CHECK(has("open the red door"));
      CHECK(has("open the blue door"));
      CHECK_FALSE(has("open the door"));
    }
  }
}

}  // namespace mira::methods
