// PpoAgent's IterationHooks and VecEnv's episode-end hook: a RewardShaper's rewards are what PPO
// learns from while the reported returns stay the env's own; an ActionTeacher sees each state
// before its action, its targets land in the Rollout, and distilling them moves the policy (and
// does nothing at coefficient 0); the episode-end hook sees each finished env in its last state.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "mira/core/rng.h"
#include "mira/env/vec_env.h"
#include "mira/nn/actor_critic.h"
#include "mira/nn/distributions.h"
#include "mira/rl/gae.h"
#include "mira/rl/ppo.h"

namespace mira::rl {
namespace {

constexpr int kNumEnvs = 4;
constexpr int kMaxSteps = 12;  // short episodes: many end in every batch

env::EnvParams DoorKey() {
  env::EnvParams params;
  params.name = "doorkey";
  params.size = 5;
  params.max_steps = kMaxSteps;
  return params;
}

env::VecEnv MakeEnvs(int num_envs = kNumEnvs) {
  return env::VecEnv(DoorKey(), env::ObsMode::kSymbolic, num_envs, {0, 1, 2, 3, 4, 5}, 1);
}

PpoOptions SmallOptions(BatchMode mode) {
  PpoOptions options;
  options.batch_mode = mode;
  options.batch_size = 128;
  options.epochs = 1;
  options.minibatch_size = 64;
  options.threads = 1;
  return options;
}

nn::ActorCriticSpec SmallSpec(const env::VecEnv& envs) {
  nn::ActorCriticSpec spec;
  spec.num_actions = envs.NumActions();
  return spec;
}

// The hook calls of an iteration in the order they happened: (kind, env).
using Events = std::vector<std::pair<char, int>>;

// Splits `events` into VecEnv steps (a run of `before` calls, then a run of `after` calls) and
// checks each step: the envs in index order, every env of the step in both runs.
void CheckStepOrder(const Events& events, char before, char after) {
  size_t at = 0;
  int steps = 0;
  while (at < events.size()) {
    std::vector<int> pre, post;
    while (at < events.size() && events[at].first == before) pre.push_back(events[at++].second);
    while (at < events.size() && events[at].first == after) post.push_back(events[at++].second);
    INFO("VecEnv step " << steps);
    REQUIRE(!pre.empty());
    CHECK(std::is_sorted(pre.begin(), pre.end()));
    CHECK(std::adjacent_find(pre.begin(), pre.end()) == pre.end());
    CHECK(post == pre);
    ++steps;
  }
  CHECK(steps >= 1);
}

// The rows of `r` that env `i` collected, in order (the Rollout is env-major).
std::vector<int> RowsOf(const Rollout& r, int i) {
  std::vector<int> rows;
  for (int t = 0; t < r.size; ++t) {
    if (r.env_index[t] == i) rows.push_back(t);
  }
  for (size_t k = 1; k < rows.size(); ++k) REQUIRE(rows[k] == rows[k - 1] + 1);
  return rows;
}

// Records every call, checks what it can see of the env, and returns reward + 0.5 + a tag that
// makes every returned value distinct.
class RecordingShaper final : public RewardShaper {
 public:
  RecordingShaper(env::VecEnv& envs, Events* events)
      : returned(envs.NumEnvs()),
        episode_returns(envs.NumEnvs()),
        envs_(envs),
        events_(events),
        lengths_(envs.NumEnvs(), 0),
        raw_returns_(envs.NumEnvs(), 0.0) {}

  float Shape(int env, float reward, const env::EpisodeEnd& end) override {
    REQUIRE(env >= 0);
    REQUIRE(env < envs_.NumEnvs());
    events_->emplace_back('S', env);
    // The step's own reward and end, counted independently of the VecEnv.
    CHECK(reward == static_cast<float>(envs_.Rewards()[env]));
    ++lengths_[env];
    raw_returns_[env] += reward;
    const bool limit = lengths_[env] == kMaxSteps;
    if (limit) CHECK(end.finished);
    if (end.finished) {
      CHECK(end.length == lengths_[env]);
      CHECK((end.terminated || end.truncated));
      if (!end.terminated) CHECK(limit);
      CHECK(end.episode_return == Approx(raw_returns_[env]).margin(1e-6));
      // Documented: the env is already on its next episode.
      CHECK(envs_.EpisodeLengths()[env] == 0);
      CHECK(envs_.At(env).StepCount() == 0);
      episode_returns[env].push_back(raw_returns_[env]);
      lengths_[env] = 0;
      raw_returns_[env] = 0.0;
    } else {
      CHECK(!end.terminated);
      CHECK(!end.truncated);
    }
    const float shaped = reward + 0.5f + 1e-3f * static_cast<float>(calls % 1000);
    returned[env].push_back(shaped);
    ++calls;
    return shaped;
  }

  int64_t calls = 0;
  std::vector<std::vector<float>> returned;  // per env, this iteration (cleared by the test)
  // Per env, the raw return of every episode that ended, in order (cleared by the test).
  std::vector<std::vector<double>> episode_returns;

 private:
  env::VecEnv& envs_;
  Events* events_;
  std::vector<int> lengths_;         // per env, steps of the running episode
  std::vector<double> raw_returns_;  // per env, its unshaped return so far
};

// Records the envs a step collects, so the shaper's calls can be matched to VecEnv steps.
class RecordingBias final : public ActionBias {
 public:
  explicit RecordingBias(Events* events) : events_(events) {}
  void Bias(int env, std::span<float>) override { events_->emplace_back('B', env); }

 private:
  Events* events_;
};

// Writes a random distribution (or, on every third call, garbage and returns false), and keeps
// what it wrote and the observation and step count it was called at.
class RecordingTeacher final : public ActionTeacher {
 public:
  RecordingTeacher(env::VecEnv& envs, Events* events)
      : per_env(envs.NumEnvs()), envs_(envs), events_(events), rng_(5) {}

  bool Target(int env, std::span<float> probs) override {
    REQUIRE(env >= 0);
    REQUIRE(env < envs_.NumEnvs());
    REQUIRE(static_cast<int>(probs.size()) == envs_.NumActions());
    events_->emplace_back('T', env);
    Call call;
    const auto obs =
        envs_.Obs().subspan(static_cast<size_t>(env) * envs_.ObsBytes(), envs_.ObsBytes());
    call.obs.assign(obs.begin(), obs.end());
    call.step_count = envs_.At(env).StepCount();
    const bool has = calls % 3 != 1;
    call.has = has;
    if (has) {
      float sum = 0.0f;
      for (float& p : probs) {
        p = 0.05f + rng_.UniformFloat();
        sum += p;
      }
      for (float& p : probs) p /= sum;
    } else {
      std::fill(probs.begin(), probs.end(), 7.0f);  // must not reach the Rollout
    }
    call.probs.assign(probs.begin(), probs.end());
    per_env[env].push_back(std::move(call));
    ++calls;
    return has;
  }

  struct Call {
    std::vector<uint8_t> obs;
    int step_count = 0;
    bool has = false;
    std::vector<float> probs;
  };
  int64_t calls = 0;
  std::vector<std::vector<Call>> per_env;  // this iteration (cleared by the test)

 private:
  env::VecEnv& envs_;
  Events* events_;
  core::Rng rng_;
};

// Always the same one-hot target.
class OneActionTeacher final : public ActionTeacher {
 public:
  explicit OneActionTeacher(int action) : action_(action) {}
  bool Target(int, std::span<float> probs) override {
    std::fill(probs.begin(), probs.end(), 0.0f);
    probs[action_] = 1.0f;
    return true;
  }

 private:
  int action_;
};

// Never has a target.
class SilentTeacher final : public ActionTeacher {
 public:
  bool Target(int, std::span<float>) override { return false; }
};

// The policy's mean probability of `action` over the rollout's observations.
double MeanProbability(const nn::ActorCritic& net, const Rollout& r, int action) {
  const int a = r.num_actions;
  auto ws = net.MakeWorkspace(r.size);
  std::vector<float> logits(static_cast<size_t>(r.size) * a), values(r.size),
      log_probs(logits.size());
  net.Forward(r.obs, r.directions, r.size, *ws, logits, values);
  nn::LogSoftmax<float>(logits, a, log_probs);
  double sum = 0.0;
  for (int t = 0; t < r.size; ++t) sum += std::exp(log_probs[static_cast<size_t>(t) * a + action]);
  return sum / r.size;
}

}  // namespace

TEST_CASE("a reward shaper's rewards are what PPO stores, reported returns stay the env's own",
          "[rl][hooks]") {
  for (BatchMode mode : {BatchMode::kFragments, BatchMode::kCompleteEpisodes}) {
    INFO("mode " << (mode == BatchMode::kFragments ? "fragments" : "complete episodes"));
    env::VecEnv envs = MakeEnvs();
    PpoAgent agent(SmallOptions(mode), SmallSpec(envs), envs, 3);
    Events events;
    RecordingShaper shaper(envs, &events);
    RecordingBias bias(&events);
    IterationHooks hooks;
    hooks.rewards = &shaper;
    hooks.bias = &bias;
    int episodes = 0;
    for (int iteration = 0; iteration < 3; ++iteration) {
      INFO("iteration " << iteration);
      events.clear();
      for (auto& v : shaper.returned) v.clear();
      for (auto& v : shaper.episode_returns) v.clear();
      const int64_t calls_before = shaper.calls;
      std::vector<env::Episode> finished;
      const PpoIterationStats stats = agent.Iterate(finished, hooks);
      const Rollout& r = agent.LastRollout();
      CHECK(stats.steps == r.size);
      // Once per collected step, the envs of each VecEnv step in index order.
      CHECK(shaper.calls - calls_before == r.size);
      CheckStepOrder(events, 'B', 'S');
      // The stored rewards are exactly the returned ones, env by env.
      for (int i = 0; i < kNumEnvs; ++i) {
        const std::vector<int> rows = RowsOf(r, i);
        REQUIRE(rows.size() == shaper.returned[i].size());
        for (size_t k = 0; k < rows.size(); ++k) {
          CHECK(r.rewards[rows[k]] == shaper.returned[i][k]);
          const bool ended = r.ends[rows[k]] != static_cast<uint8_t>(StepEnd::kNone);
          CHECK(ended == (r.episode_step[rows[k]] + 1 == kMaxSteps ||
                          r.ends[rows[k]] == static_cast<uint8_t>(StepEnd::kTerminated)));
        }
      }
      // The finished episodes report the env's own (unshaped) returns, env by env in order.
      std::vector<size_t> seen(kNumEnvs, 0);
      for (const env::Episode& f : finished) {
        REQUIRE(seen[f.env_index] < shaper.episode_returns[f.env_index].size());
        CHECK(f.episode_return ==
              Approx(shaper.episode_returns[f.env_index][seen[f.env_index]]).margin(1e-6));
        CHECK(f.length <= kMaxSteps);
        ++seen[f.env_index];
      }
      for (int i = 0; i < kNumEnvs; ++i) CHECK(seen[i] == shaper.episode_returns[i].size());
      episodes += static_cast<int>(finished.size());
    }
    CHECK(episodes >= 3 * kNumEnvs);
  }
}

TEST_CASE("an action teacher sees each state before its action and its targets reach the Rollout",
          "[rl][hooks]") {
  for (BatchMode mode : {BatchMode::kFragments, BatchMode::kCompleteEpisodes}) {
    INFO("mode " << (mode == BatchMode::kFragments ? "fragments" : "complete episodes"));
    env::VecEnv envs = MakeEnvs();
    PpoAgent agent(SmallOptions(mode), SmallSpec(envs), envs, 4);
    Events events;
    RecordingTeacher teacher(envs, &events);
    RecordingShaper shaper(envs, &events);  // marks the end of each VecEnv step
    IterationHooks hooks;
    hooks.teacher = &teacher;
    hooks.rewards = &shaper;
    hooks.distill_coef = 0.5;
    for (int iteration = 0; iteration < 2; ++iteration) {
      INFO("iteration " << iteration);
      events.clear();
      for (auto& v : teacher.per_env) v.clear();
      const int64_t calls_before = teacher.calls;
      std::vector<env::Episode> finished;
      const PpoIterationStats stats = agent.Iterate(finished, hooks);
      const Rollout& r = agent.LastRollout();
      const int a = r.num_actions;
      const int ob = r.obs_bytes;
      CHECK(teacher.calls - calls_before == r.size);
      // Each step's Target came before that step's env step (the shaper runs after it).
      CheckStepOrder(events, 'T', 'S');
      REQUIRE(r.teacher_probs.size() == static_cast<size_t>(r.size) * a);
      REQUIRE(r.has_teacher.size() == static_cast<size_t>(r.size));
      int64_t taught = 0;
      for (int i = 0; i < kNumEnvs; ++i) {
        const std::vector<int> rows = RowsOf(r, i);
        REQUIRE(rows.size() == teacher.per_env[i].size());
        for (size_t k = 0; k < rows.size(); ++k) {
          const int t = rows[k];
          const RecordingTeacher::Call& call = teacher.per_env[i][k];
          INFO("env " << i << " step " << k);
          // Called on the state the action was taken in.
          CHECK(std::equal(call.obs.begin(), call.obs.end(),
                           r.obs.begin() + static_cast<size_t>(t) * ob));
          CHECK(call.step_count == r.episode_step[t]);
          CHECK(r.has_teacher[t] == (call.has ? 1 : 0));
          for (int j = 0; j < a; ++j) {
            const float stored = r.teacher_probs[static_cast<size_t>(t) * a + j];
            CHECK(stored == (call.has ? call.probs[j] : 0.0f));
          }
          taught += call.has ? 1 : 0;
        }
      }
      CHECK(stats.teacher_fraction == static_cast<double>(taught) / r.size);
      CHECK(stats.teacher_fraction > 0.5);
      CHECK(stats.teacher_fraction < 0.8);
    }
  }
}

TEST_CASE("without a teacher the Rollout holds no targets and nothing is distilled",
          "[rl][hooks]") {
  env::VecEnv envs = MakeEnvs();
  PpoAgent agent(SmallOptions(BatchMode::kFragments), SmallSpec(envs), envs, 5);
  IterationHooks hooks;
  hooks.distill_coef = 3.0;  // ignored without a teacher
  std::vector<env::Episode> finished;
  const PpoIterationStats stats = agent.Iterate(finished, hooks);
  CHECK(agent.LastRollout().teacher_probs.empty());
  CHECK(agent.LastRollout().has_teacher.empty());
  CHECK(stats.teacher_fraction == 0.0);
  CHECK(stats.distill_loss == 0.0);
}

TEST_CASE("the reported distillation loss is coef times the mean cross-entropy over the batch",
          "[rl][hooks]") {
  // With a zero learning rate the network never changes, so every minibatch sees the behaviour
  // policy; the masked third of the rows still counts in the mean.
  env::VecEnv envs = MakeEnvs();
  PpoOptions options = SmallOptions(BatchMode::kFragments);
  options.batch_size = 256;
  options.lr = nn::LrSchedule::Constant(0.0);
  PpoAgent agent(options, SmallSpec(envs), envs, 6);
  Events events;
  RecordingTeacher teacher(envs, &events);
  IterationHooks hooks;
  hooks.teacher = &teacher;
  hooks.distill_coef = 2.5;
  std::vector<env::Episode> finished;
  const PpoIterationStats stats = agent.Iterate(finished, hooks);
  const Rollout& r = agent.LastRollout();
  const int a = r.num_actions;
  REQUIRE(r.size == 256);
  REQUIRE(stats.minibatch_updates == 4);
  double sum = 0.0;
  for (int t = 0; t < r.size; ++t) {
    if (!r.has_teacher[t]) continue;
    for (int j = 0; j < a; ++j) {
      const size_t at = static_cast<size_t>(t) * a + j;
      sum -= static_cast<double>(r.teacher_probs[at]) * r.log_probs[at];
    }
  }
  CHECK(stats.distill_loss > 0.0);
  CHECK(stats.distill_loss == Approx(2.5 * sum / r.size).epsilon(1e-4));
}

TEST_CASE("distilling a one-action teacher raises that action's probability", "[rl][hooks]") {
  constexpr int kTaught = 6;  // MiniGrid's "done": nothing else favours it
  env::VecEnv envs = MakeEnvs();
  PpoOptions options = SmallOptions(BatchMode::kFragments);
  options.batch_size = 256;
  options.epochs = 2;
  options.lr = nn::LrSchedule::Constant(1e-3);
  PpoAgent agent(options, SmallSpec(envs), envs, 7);
  OneActionTeacher teacher(kTaught);
  IterationHooks hooks;
  hooks.teacher = &teacher;
  hooks.distill_coef = 10.0;
  std::vector<env::Episode> finished;
  std::vector<double> losses;
  double before = 0.0;
  const nn::ActorCritic initial = agent.Network();
  for (int iteration = 0; iteration < 4; ++iteration) {
    const PpoIterationStats stats = agent.Iterate(finished, hooks);
    if (iteration == 0) before = MeanProbability(initial, agent.LastRollout(), kTaught);
    CHECK(stats.teacher_fraction == 1.0);
    CHECK(stats.distill_loss > 0.0);
    losses.push_back(stats.distill_loss);
  }
  const double after = MeanProbability(agent.Network(), agent.LastRollout(), kTaught);
  INFO("p(taught) before " << before << " after " << after);
  CHECK(before < 0.3);
  CHECK(after > 0.6);
  CHECK(losses.back() < 0.5 * losses.front());
}

TEST_CASE("a teacher changes nothing at distill_coef 0 or when it never answers", "[rl][hooks]") {
  // The reference run: no hooks at all.
  env::VecEnv plain_envs = MakeEnvs();
  PpoOptions options = SmallOptions(BatchMode::kFragments);
  options.epochs = 2;
  PpoAgent plain(options, SmallSpec(plain_envs), plain_envs, 8);
  std::vector<env::Episode> plain_finished;
  std::vector<PpoIterationStats> plain_stats;
  for (int iteration = 0; iteration < 2; ++iteration)
    plain_stats.push_back(plain.Iterate(plain_finished, IterationHooks{}));

  OneActionTeacher always(3);
  SilentTeacher silent;
  const std::pair<ActionTeacher*, double> cases[] = {{&always, 0.0}, {&silent, 5.0}};
  for (const auto& [teacher, coef] : cases) {
    INFO("coef " << coef);
    env::VecEnv envs = MakeEnvs();
    PpoAgent agent(options, SmallSpec(envs), envs, 8);
    IterationHooks hooks;
    hooks.teacher = teacher;
    hooks.distill_coef = coef;
    std::vector<env::Episode> finished;
    for (int iteration = 0; iteration < 2; ++iteration) {
      const PpoIterationStats stats = agent.Iterate(finished, hooks);
      CHECK(stats.distill_loss == 0.0);
      CHECK(stats.loss == plain_stats[iteration].loss);
    }
    CHECK(agent.LastRollout().actions == plain.LastRollout().actions);
    const auto p = agent.Network().Params();
    const auto q = plain.Network().Params();
    REQUIRE(p.size() == q.size());
    CHECK(std::equal(p.begin(), p.end(), q.begin()));
    CHECK(finished.size() == plain_finished.size());
  }
}

TEST_CASE("the episode-end hook sees each finished env once, in its last state, in env order",
          "[rl][hooks]") {
  env::VecEnv envs = MakeEnvs(3);
  envs.ResetAll();
  struct Call {
    int env;
    const env::Env* address;
    int step_count;
    int vec_length;  // VecEnv's running length of that env at the call
    bool done;
    std::vector<uint8_t> obs;
  };
  std::vector<Call> calls;
  envs.SetEpisodeEndHook([&](int i, const env::Env& e) {
    Call c{i, &e, e.StepCount(), envs.EpisodeLengths()[i], e.Done(), {}};
    c.obs.resize(envs.ObsBytes());
    e.WriteObs(envs.Mode(), c.obs.data());
    calls.push_back(std::move(c));
  });
  core::Rng rng(11);
  std::vector<int> actions(3);
  int finished = 0;
  for (int t = 0; t < 200; ++t) {
    // Now and then an env sits a step out (negative action: no step, no end).
    for (int& a : actions)
      a = rng.UniformDouble() < 0.1 ? -1 : static_cast<int>(rng.UniformInt(0, envs.NumActions()));
    calls.clear();
    envs.Step(actions);
    std::vector<int> expected;
    for (int i = 0; i < 3; ++i) {
      if (envs.Ends()[i].finished) expected.push_back(i);
    }
    INFO("step " << t);
    REQUIRE(calls.size() == expected.size());
    for (size_t k = 0; k < calls.size(); ++k) {
      const Call& c = calls[k];
      const int i = expected[k];
      CHECK(c.env == i);
      CHECK(c.address == &envs.At(i));
      CHECK(c.done);
      CHECK(c.step_count == envs.Ends()[i].length);
      CHECK(c.vec_length == envs.Ends()[i].length);
      const auto final_obs = envs.FinalObs(i);
      CHECK(std::equal(c.obs.begin(), c.obs.end(), final_obs.begin(), final_obs.end()));
      // The env itself has moved on by now.
      CHECK(envs.At(i).StepCount() == 0);
    }
    finished += static_cast<int>(calls.size());
  }
  CHECK(finished >= 30);

  // Restoring a state replays each env's actions without ending an episode: no calls, on this
  // VecEnv or on a fresh one with its own hook; afterwards both call it alike.
  for (int t = 0; t < 5; ++t) {
    for (int& a : actions) a = static_cast<int>(rng.UniformInt(0, envs.NumActions()));
    envs.Step(actions);
  }
  const env::VecEnvState state = envs.GetState();
  calls.clear();
  envs.SetState(state);
  CHECK(calls.empty());
  env::VecEnv twin = MakeEnvs(3);
  std::vector<int> twin_calls;
  twin.SetEpisodeEndHook([&](int i, const env::Env&) { twin_calls.push_back(i); });
  twin.SetState(state);
  CHECK(twin_calls.empty());
  for (int t = 0; t < 40; ++t) {
    for (int& a : actions) a = static_cast<int>(rng.UniformInt(0, envs.NumActions()));
    envs.Step(actions);
    twin.Step(actions);
  }
  std::vector<int> own;
  for (const Call& c : calls) own.push_back(c.env);
  CHECK(!own.empty());
  CHECK(twin_calls == own);
}

TEST_CASE("the episode-end hook fires once per episode PPO reports finished", "[rl][hooks]") {
  env::VecEnv envs = MakeEnvs();
  std::vector<std::pair<int, int>> calls;  // (env, StepCount)
  envs.SetEpisodeEndHook([&](int i, const env::Env& e) { calls.emplace_back(i, e.StepCount()); });
  PpoAgent agent(SmallOptions(BatchMode::kCompleteEpisodes), SmallSpec(envs), envs, 9);
  std::vector<env::Episode> finished;
  agent.Iterate(finished, IterationHooks{});
  REQUIRE(calls.size() == finished.size());
  REQUIRE(!finished.empty());
  for (size_t k = 0; k < finished.size(); ++k) {
    CHECK(calls[k].first == finished[k].env_index);
    CHECK(calls[k].second == finished[k].length);
  }
}

}  // namespace mira::rl
