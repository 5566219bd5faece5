// The utility U: Similarity, the phase runs of a batch, and ComputeUtility by hand and against
// a brute-force reference of the paper's Compute-Utility algorithm with tail alignment.
#include "mira/shaping/utility.h"

#include <fmt/format.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "mira/core/rng.h"
#include "mira/rl/gae.h"

namespace mira::shaping {
namespace {

using env::Entity;
using env::Phase;
using env::Subgoal;
using memory::Step;
using memory::TokenSet;
using rl::StepEnd;

Step MakeStep(int x, int y, int dir, int action) {
  Step s;
  s.state.x = x;
  s.state.y = y;
  s.state.dir = dir;
  s.action = action;
  return s;
}

TEST_CASE("Similarity has the paper's four levels", "[shaping][utility]") {
  const SimilarityLevels l;
  const Step node = MakeStep(3, 2, 1, 2);
  // high: same cell, direction and action.
  CHECK(Similarity(MakeStep(3, 2, 1, 2), node, l) == 1.0);
  // mid: same cell and action, another direction (one turn or two).
  CHECK(Similarity(MakeStep(3, 2, 0, 2), node, l) == 0.7);
  CHECK(Similarity(MakeStep(3, 2, 2, 2), node, l) == 0.7);
  CHECK(Similarity(MakeStep(3, 2, 3, 2), node, l) == 0.7);
  // low: directions equal or one turn apart, without the cell-and-action match.
  CHECK(Similarity(MakeStep(5, 5, 1, 2), node, l) == 0.4);  // another cell
  CHECK(Similarity(MakeStep(5, 5, 0, 0), node, l) == 0.4);
  CHECK(Similarity(MakeStep(5, 5, 2, 1), node, l) == 0.4);
  CHECK(Similarity(MakeStep(3, 2, 1, 0), node, l) == 0.4);  // same cell, another action
  CHECK(Similarity(MakeStep(3, 2, 2, 5), node, l) == 0.4);
  CHECK(Similarity(MakeStep(3, 5, 1, 2), node, l) == 0.4);  // same column only
  // none: opposite directions without the cell-and-action match.
  CHECK(Similarity(MakeStep(5, 5, 3, 2), node, l) == 0.0);
  CHECK(Similarity(MakeStep(3, 2, 3, 0), node, l) == 0.0);
  // Direction arithmetic wraps: 0 and 3 are one turn apart.
  CHECK(Similarity(MakeStep(9, 9, 3, 0), MakeStep(1, 1, 0, 1), l) == 0.4);
  CHECK(Similarity(MakeStep(9, 9, 0, 0), MakeStep(1, 1, 3, 1), l) == 0.4);
  CHECK(Similarity(MakeStep(9, 9, 0, 0), MakeStep(1, 1, 2, 1), l) == 0.0);
}

TEST_CASE("Similarity uses the configured levels", "[shaping][utility]") {
  SimilarityLevels l;
  l.high = 0.9;
  l.mid = 0.5;
  l.low = 0.1;
  const Step node = MakeStep(1, 1, 0, 2);
  CHECK(Similarity(MakeStep(1, 1, 0, 2), node, l) == 0.9);
  CHECK(Similarity(MakeStep(1, 1, 2, 2), node, l) == 0.5);
  CHECK(Similarity(MakeStep(2, 1, 0, 2), node, l) == 0.1);
  CHECK(Similarity(MakeStep(2, 1, 2, 2), node, l) == 0.0);
}

TEST_CASE("Similarity without direction (FrozenLake) matches cell and action only",
          "[shaping][utility]") {
  SimilarityLevels l;
  l.use_direction = false;
  const Step node = MakeStep(2, 3, 0, 1);
  CHECK(Similarity(MakeStep(2, 3, 0, 1), node, l) == 1.0);
  CHECK(Similarity(MakeStep(2, 3, 2, 1), node, l) == 1.0);  // direction ignored
  CHECK(Similarity(MakeStep(2, 3, 0, 2), node, l) == 0.0);  // another action
  CHECK(Similarity(MakeStep(2, 2, 0, 1), node, l) == 0.0);  // another cell, same direction
  CHECK(Similarity(MakeStep(3, 3, 1, 1), node, l) == 0.0);
  l.high = 0.6;
  CHECK(Similarity(MakeStep(2, 3, 3, 1), node, l) == 0.6);
}

Subgoal MakeSubgoal(int stage, Entity entity, Phase phase, int colour = -1) {
  Subgoal s;
  s.stage = stage;
  s.entity = entity;
  s.phase = phase;
  s.colour = colour;
  return s;
}

// The batch arrays an AgentTrace views.
struct TraceData {
  std::vector<env::SymbolicState> states;
  std::vector<int> actions;
  std::vector<Subgoal> subgoals;
  std::vector<int> distances;
  std::vector<uint64_t> levels;
  std::vector<int> env_index;
  std::vector<int> episode_step;
  std::vector<uint8_t> ends;
  std::vector<float> rewards;

  void Add(int env, int episode_step_index, uint64_t level, const Subgoal& subgoal,
           const Step& step, StepEnd end = StepEnd::kNone, float reward = 0.0f) {
    states.push_back(step.state);
    actions.push_back(step.action);
    subgoals.push_back(subgoal);
    distances.push_back(0);
    levels.push_back(level);
    env_index.push_back(env);
    episode_step.push_back(episode_step_index);
    ends.push_back(static_cast<uint8_t>(end));
    rewards.push_back(reward);
  }

  AgentTrace View() const {
    AgentTrace t;
    t.states = states;
    t.actions = actions;
    t.subgoals = subgoals;
    t.distances = distances;
    t.levels = levels;
    t.env_index = env_index;
    t.episode_step = episode_step;
    t.ends = ends;
    t.rewards = rewards;
    return t;
  }
};

TEST_CASE("PhaseRuns cuts at episode and stage boundaries", "[shaping][utility]") {
  const Subgoal s0 = MakeSubgoal(0, Entity::kKey, Phase::kNavigate);
  const Subgoal s1 = MakeSubgoal(1, Entity::kKey, Phase::kPickup);
  const Subgoal s2 = MakeSubgoal(2, Entity::kDoor, Phase::kNavigate);
  const Step any = MakeStep(1, 1, 0, 2);
  TraceData d;
  // env 0: a successful episode (stages 0 0 1 2 2), then one still running.
  d.Add(0, 0, 7, s0, any);
  d.Add(0, 1, 7, s0, any);
  d.Add(0, 2, 7, s1, any, StepEnd::kNone, 0.0f);
  d.Add(0, 3, 7, s2, any);
  d.Add(0, 4, 7, s2, any, StepEnd::kTerminated, 0.8f);
  d.Add(0, 0, 3, s0, any);  // 5
  d.Add(0, 1, 3, s0, any);
  d.Add(0, 2, 3, s0, any);
  // env 1: an episode begun in an earlier batch, back from stage 2 to 1 (a door closed again),
  // cut by the step limit; then one that fails.
  d.Add(1, 5, 2, s2, any);  // 8
  d.Add(1, 6, 2, s2, any, StepEnd::kNone, 0.25f);
  d.Add(1, 7, 2, s1, any, StepEnd::kTruncated, 0.0f);
  d.Add(1, 0, 4, s0, any);  // 11
  d.Add(1, 1, 4, s0, any, StepEnd::kTerminated, 0.0f);
  // env 2: a new episode starts (episode_step 0) without an end flag before it.
  d.Add(2, 3, 5, s0, any);  // 13
  d.Add(2, 4, 5, s0, any);
  d.Add(2, 0, 6, s0, any);  // 15
  d.Add(2, 1, 6, s0, any);
  // env 3 right after env 2 in the same stage: another env, another episode.
  d.Add(3, 9, 6, s0, any);  // 17

  const std::vector<PhaseRun> runs = PhaseRuns(d.View());
  struct Expected {
    int begin, end, stage;
    uint64_t level;
    bool completed, last, ended, success;
    double ret;
  };
  const std::vector<Expected> expected = {
      {0, 2, 0, 7, true, false, true, true, 0.8},
      {2, 3, 1, 7, true, false, true, true, 0.8},
      {3, 5, 2, 7, true, true, true, true, 0.8},
      {5, 8, 0, 3, false, true, false, false, 0.0},
      {8, 10, 2, 2, false, false, true, false, 0.25},
      {10, 11, 1, 2, false, true, true, false, 0.25},
      {11, 13, 0, 4, false, true, true, false, 0.0},
      {13, 15, 0, 5, false, true, false, false, 0.0},
      {15, 17, 0, 6, false, true, false, false, 0.0},
      {17, 18, 0, 6, false, true, false, false, 0.0},
  };
  REQUIRE(runs.size() == expected.size());
  for (size_t i = 0; i < runs.size(); ++i) {
    INFO("run " << i);
    const PhaseRun& r = runs[i];
    const Expected& e = expected[i];
    CHECK(r.begin == e.begin);
    CHECK(r.end == e.end);
    CHECK(r.Length() == e.end - e.begin);
    CHECK(r.subgoal.stage == e.stage);
    CHECK(r.subgoal == d.subgoals[e.begin]);
    CHECK(r.tokens == memory::SubgoalTokenSet(d.subgoals[e.begin]));
    CHECK(r.level == e.level);
    CHECK(r.completed == e.completed);
    CHECK(r.last_in_episode == e.last);
    CHECK(r.episode_ended == e.ended);
    CHECK(r.episode_success == e.success);
    CHECK(r.episode_return == Approx(e.ret));
  }
}

TEST_CASE("PhaseRuns of an empty trace is empty", "[shaping][utility]") {
  const TraceData d;
  CHECK(PhaseRuns(d.View()).empty());
}

// Goals k0 "go to the key", k1 "pick up the key", g0 "reach the goal".
memory::Graph HandGraph() {
  memory::Graph g;
  for (const auto& [id, text] : std::vector<std::pair<std::string, std::string>>{
           {"k0", "go to the key"}, {"k1", "pick up the key"}, {"g0", "reach the goal"}}) {
    memory::GoalNode n;
    n.id = id;
    n.text = text;
    n.tokens = memory::ParseSubgoalTokens(text);
    n.final_goal = id == "g0";
    g.AddGoal(n);
  }
  return g;
}

memory::Segment MakeSegment(uint64_t id, std::optional<uint64_t> level, const std::string& zeta,
                            double c, double r_hat, const std::vector<Step>& steps) {
  memory::Segment s;
  s.id = id;
  s.level = level;
  s.zeta = zeta;
  s.confidence = c;
  s.r_hat = r_hat;
  s.steps = steps;
  return s;
}

TEST_CASE("ComputeUtility aligns each run's tail with each segment's tail", "[shaping][utility]") {
  memory::Graph g = HandGraph();
  // Level 5, go to the key: c r_hat = 0.4.
  g.Insert(MakeSegment(1, 5, "k0", 0.8, 0.5,
                       {MakeStep(2, 1, 0, 2), MakeStep(3, 1, 0, 2), MakeStep(4, 1, 0, 0)}));
  // Any level, pick up the key: c r_hat = 1, rho against "go to the key" = 1/3.
  g.Insert(MakeSegment(2, std::nullopt, "k1", 1.0, 1.0, {MakeStep(4, 1, 3, 2)}));
  // Level 6 only.
  g.Insert(MakeSegment(3, 6, "k0", 1.0, 1.0, {MakeStep(0, 1, 0, 2), MakeStep(1, 1, 0, 2)}));

  const Subgoal key = MakeSubgoal(0, Entity::kKey, Phase::kNavigate);
  const Subgoal goal = MakeSubgoal(4, Entity::kGoal, Phase::kReach);
  TraceData d;
  // Run 0 (level 5): five steps; its last three meet segment 1, its last one segment 2.
  d.Add(0, 0, 5, key, MakeStep(0, 1, 0, 2));
  d.Add(0, 1, 5, key, MakeStep(1, 1, 0, 2));
  d.Add(0, 2, 5, key, MakeStep(2, 1, 0, 2));  // high: 0.4
  d.Add(0, 3, 5, key, MakeStep(3, 1, 1, 2));  // mid: 0.28
  d.Add(0, 4, 5, key, MakeStep(4, 1, 2, 0));  // mid 0.28; segment 2: low 0.4 / 3 = 0.133
  // Run 1 (level 5, after it): two steps against segment 1's last two.
  d.Add(0, 5, 5, goal, MakeStep(3, 1, 0, 2));  // high, but rho(goal, key) = 0
  d.Add(0, 6, 5, goal, MakeStep(4, 1, 0, 0), StepEnd::kTerminated, 0.9f);
  // Run 2 (level 6): two steps against segment 3 (and segment 2).
  d.Add(1, 0, 6, key, MakeStep(0, 1, 0, 2));  // high: 1
  d.Add(1, 1, 6, key, MakeStep(1, 1, 3, 1));  // low: 0.4; segment 2: low 0.4 / 3
  // Run 3 (level 9): only segment 2 applies.
  d.Add(2, 0, 9, key, MakeStep(4, 1, 3, 2));  // high: 1 / 3

  const AgentTrace trace = d.View();
  const std::vector<PhaseRun> runs = PhaseRuns(trace);
  REQUIRE(runs.size() == 4);
  const UtilityResult r = ComputeUtility(g, trace, runs, SimilarityLevels{});
  const std::vector<double> expected = {0.0, 0.0, 0.4, 0.28, 0.28, 0.0, 0.0, 1.0, 0.4, 1.0 / 3.0};
  REQUIRE(r.u.size() == expected.size());
  for (size_t t = 0; t < expected.size(); ++t) {
    INFO("step " << t);
    CHECK(r.u[t] == Approx(expected[t]).margin(1e-6));
  }
  CHECK(r.contributors == std::vector<uint64_t>{1, 2, 3});
  REQUIRE(r.follows.size() == 4);
  // Run 0: segment 1 (3 aligned steps, all with its cell and action), then segment 2 (0 of 1).
  REQUIRE(r.follows[0].size() == 2);
  CHECK(r.follows[0][0].segment == 1);
  CHECK(r.follows[0][0].fraction == Approx(1.0));
  CHECK(r.follows[0][1].segment == 2);
  CHECK(r.follows[0][1].fraction == 0.0);
  REQUIRE(r.follows[1].size() == 2);
  CHECK(r.follows[1][0].segment == 1);
  CHECK(r.follows[1][0].fraction == Approx(1.0));
  REQUIRE(r.follows[2].size() == 2);
  CHECK(r.follows[2][0].segment == 3);
  CHECK(r.follows[2][0].fraction == Approx(0.5));
  CHECK(r.follows[2][1].segment == 2);
  REQUIRE(r.follows[3].size() == 1);
  CHECK(r.follows[3][0].segment == 2);
  CHECK(r.follows[3][0].fraction == Approx(1.0));
}

TEST_CASE("ComputeUtility is zero without segments for the level", "[shaping][utility]") {
  memory::Graph g = HandGraph();
  g.Insert(MakeSegment(1, 5, "k0", 1.0, 1.0, {MakeStep(0, 1, 0, 2)}));
  TraceData d;
  d.Add(0, 0, 4, MakeSubgoal(0, Entity::kKey, Phase::kNavigate), MakeStep(0, 1, 0, 2));
  const AgentTrace trace = d.View();
  const std::vector<PhaseRun> runs = PhaseRuns(trace);
  const UtilityResult r = ComputeUtility(g, trace, runs, SimilarityLevels{});
  CHECK(r.u == std::vector<float>{0.0f});
  CHECK(r.contributors.empty());
  REQUIRE(r.follows.size() == 1);
  CHECK(r.follows[0].empty());
}

TEST_CASE("a follow counts only aligned steps with the segment's cell and action",
          "[shaping][utility]") {
  // Every agent step has the segment's action and direction but another cell.
  memory::Graph g = HandGraph();
  g.Insert(MakeSegment(1, 5, "k0", 1.0, 1.0, {MakeStep(0, 1, 0, 2), MakeStep(1, 1, 0, 2)}));
  TraceData d;
  const Subgoal key = MakeSubgoal(0, Entity::kKey, Phase::kNavigate);
  d.Add(0, 0, 5, key, MakeStep(4, 4, 0, 2));
  d.Add(0, 1, 5, key, MakeStep(5, 4, 0, 2));
  const AgentTrace trace = d.View();
  const std::vector<PhaseRun> runs = PhaseRuns(trace);
  for (const SimilarityLevels& levels :
       {SimilarityLevels{}, SimilarityLevels{1.0, 0.0, 0.4, true},
        SimilarityLevels{1.0, 0.5, 0.5, true}, SimilarityLevels{1.0, 0.3, 0.6, true}}) {
    INFO("levels high " << levels.high << " mid " << levels.mid << " low " << levels.low);
    const UtilityResult r = ComputeUtility(g, trace, runs, levels);
    REQUIRE(r.follows[0].size() == 1);
    CHECK(r.follows[0][0].fraction == 0.0);
  }
}

// ---- The brute-force reference.

// Algorithm "Similarity Score" as the paper writes it.
double RefSimilarity(const Step& a, const Step& m, const SimilarityLevels& l) {
  const bool cell = a.state.x == m.state.x && a.state.y == m.state.y;
  const bool action = a.action == m.action;
  if (!l.use_direction) return cell && action ? l.high : 0.0;
  if (cell && action && a.state.dir == m.state.dir) return l.high;
  if (cell && action) return l.mid;
  const bool within_one_turn = a.state.dir == m.state.dir || (a.state.dir + 1) % 4 == m.state.dir ||
                               (a.state.dir + 3) % 4 == m.state.dir;
  return within_one_turn ? l.low : 0.0;
}

double RefJaccard(TokenSet a, TokenSet b) {
  const std::vector<std::string> na = memory::TokenNames(a), nb = memory::TokenNames(b);
  std::set<std::string> both, either;
  for (const auto& t : na) either.insert(t);
  for (const auto& t : nb) either.insert(t);
  for (const auto& t : na) {
    if (std::find(nb.begin(), nb.end(), t) != nb.end()) both.insert(t);
  }
  return either.empty() ? 0.0 : static_cast<double>(both.size()) / either.size();
}

// [begin, end) of every maximal stretch of one env's episode in one plan stage.
std::vector<std::pair<int, int>> RefRuns(const TraceData& d) {
  std::vector<std::pair<int, int>> runs;
  const int n = static_cast<int>(d.actions.size());
  for (int t = 0; t < n; ++t) {
    const bool same = t > 0 && d.env_index[t] == d.env_index[t - 1] && d.episode_step[t] != 0 &&
                      d.ends[t - 1] == static_cast<uint8_t>(StepEnd::kNone) &&
                      d.subgoals[t].stage == d.subgoals[t - 1].stage;
    if (same) {
      runs.back().second = t + 1;
    } else {
      runs.push_back({t, t + 1});
    }
  }
  return runs;
}

struct RefResult {
  std::vector<double> u;
  std::set<uint64_t> contributors;
  std::vector<std::vector<std::pair<uint64_t, double>>> follows;
};

RefResult RefUtility(const memory::Graph& g, const TraceData& d, const SimilarityLevels& l) {
  RefResult out;
  out.u.assign(d.actions.size(), 0.0);
  for (const auto& [begin, end] : RefRuns(d)) {
    const uint64_t level = d.levels[begin];
    const TokenSet run_tokens = memory::SubgoalTokenSet(d.subgoals[begin]);
    // Candidates: the run's level first, then any level, each in id order.
    std::vector<const memory::Segment*> candidates;
    for (const memory::Segment& s : g.Segments()) {
      if (s.level && *s.level == level) candidates.push_back(&s);
    }
    for (const memory::Segment& s : g.Segments()) {
      if (!s.level) candidates.push_back(&s);
    }
    auto& follows = out.follows.emplace_back();
    for (const memory::Segment* m : candidates) {
      const memory::GoalNode* goal = g.FindGoal(m->zeta);
      const double rho = RefJaccard(run_tokens, goal ? goal->tokens : 0);
      const int length = end - begin;
      const int size = static_cast<int>(m->steps.size());
      const int n = std::min(length, size);
      int same_cell_and_action = 0;
      for (int t = begin; t < end; ++t) {
        // The step's place in the tail alignment (the run's last n against the segment's).
        const int from_end = end - 1 - t;
        if (from_end >= n) continue;
        const Step& ref = m->steps[static_cast<size_t>(size - 1 - from_end)];
        const Step agent{d.states[t], d.actions[t]};
        const double u = m->confidence * m->r_hat * rho * RefSimilarity(agent, ref, l);
        out.u[t] = std::max(out.u[t], u);
        if (u > 0.0) out.contributors.insert(m->id);
        if (agent.state.x == ref.state.x && agent.state.y == ref.state.y &&
            agent.action == ref.action) {
          ++same_cell_and_action;
        }
      }
      follows.push_back({m->id, n > 0 ? static_cast<double>(same_cell_and_action) / n : 0.0});
    }
  }
  return out;
}

TEST_CASE("ComputeUtility matches a brute-force reference on random graphs and traces",
          "[shaping][utility]") {
  const std::vector<Subgoal> plan = {MakeSubgoal(0, Entity::kKey, Phase::kNavigate),
                                     MakeSubgoal(1, Entity::kKey, Phase::kPickup),
                                     MakeSubgoal(2, Entity::kDoor, Phase::kNavigate, env::kYellow),
                                     MakeSubgoal(3, Entity::kDoor, Phase::kToggle, env::kYellow),
                                     MakeSubgoal(4, Entity::kGoal, Phase::kReach)};
  const std::vector<std::string> token_pool = {"key",      "door",   "goal",   "yellow",
                                               "navigate", "pickup", "toggle", "reach"};
  for (uint64_t seed = 0; seed < 300; ++seed) {
    core::Rng rng(core::DeriveSeed(seed, "utility_test"));
    const auto uniform = [&](int lo, int hi) { return static_cast<int>(rng.UniformInt(lo, hi)); };
    // Goals with random token sets; segments may name one more goal than there is.
    memory::Graph g;
    const int num_goals = uniform(1, 5);
    for (int k = 0; k < num_goals; ++k) {
      memory::GoalNode n;
      n.id = fmt::format("k{}", k);
      n.text = n.id;
      for (const std::string& t : token_pool) {
        if (uniform(0, 3) == 0) n.tokens |= *memory::TokenBit(t);
      }
      g.AddGoal(n);
    }
    const int num_segments = uniform(0, 7);
    for (int k = 0; k < num_segments; ++k) {
      std::vector<Step> steps;
      const int len = uniform(1, 6);
      for (int j = 0; j < len; ++j) {
        steps.push_back(MakeStep(uniform(0, 3), uniform(0, 3), uniform(0, 4), uniform(0, 3)));
      }
      const int level = uniform(-1, 2);  // -1: any level
      const std::string zeta = fmt::format("k{}", uniform(0, num_goals + 1));
      const double c = uniform(0, 4) == 0 ? 0.0 : rng.UniformDouble();
      const double r_hat = uniform(0, 4) == 0 ? 1.0 : rng.UniformDouble();
      g.Insert(MakeSegment(0, level < 0 ? std::nullopt : std::optional<uint64_t>(level), zeta, c,
                           r_hat, steps));
    }
    // A trace of a few envs, episodes and stages.
    TraceData d;
    const int num_envs = uniform(1, 4);
    for (int e = 0; e < num_envs; ++e) {
      int episode_step = uniform(0, 3);
      int stage = uniform(0, 3);
      uint64_t level = static_cast<uint64_t>(uniform(0, 3));
      const int len = uniform(1, 16);
      for (int t = 0; t < len; ++t) {
        StepEnd end = StepEnd::kNone;
        float reward = 0.0f;
        const int roll = uniform(0, 12);
        if (roll == 0) end = StepEnd::kTerminated, reward = uniform(0, 2) ? 0.7f : 0.0f;
        if (roll == 1) end = StepEnd::kTruncated;
        d.Add(e, episode_step, level, plan[static_cast<size_t>(stage)],
              MakeStep(uniform(0, 3), uniform(0, 3), uniform(0, 4), uniform(0, 3)), end, reward);
        ++episode_step;
        if (uniform(0, 4) == 0) stage = std::min(4, stage + 1);
        if (uniform(0, 10) == 0) stage = std::max(0, stage - 1);
        if (end != StepEnd::kNone) {
          episode_step = 0;
          stage = 0;
          level = static_cast<uint64_t>(uniform(0, 3));
        }
      }
    }
    SimilarityLevels levels;
    levels.use_direction = uniform(0, 4) != 0;
    if (uniform(0, 2) == 0) {
      levels.high = 0.8 + 0.2 * rng.UniformDouble();
      levels.mid = 0.45 + 0.3 * rng.UniformDouble();
      levels.low = 0.05 + 0.35 * rng.UniformDouble();
    }
    INFO("seed " << seed);

    const AgentTrace trace = d.View();
    const std::vector<PhaseRun> runs = PhaseRuns(trace);
    const std::vector<std::pair<int, int>> ref_runs = RefRuns(d);
    REQUIRE(runs.size() == ref_runs.size());
    for (size_t i = 0; i < runs.size(); ++i) {
      CHECK(runs[i].begin == ref_runs[i].first);
      CHECK(runs[i].end == ref_runs[i].second);
    }
    const UtilityResult r = ComputeUtility(g, trace, runs, levels);
    const RefResult ref = RefUtility(g, d, levels);
    REQUIRE(r.u.size() == ref.u.size());
    for (size_t t = 0; t < ref.u.size(); ++t) {
      INFO("step " << t);
      CHECK(r.u[t] == Approx(ref.u[t]).margin(1e-6));
      CHECK(r.u[t] >= 0.0f);
      CHECK(r.u[t] <= 1.0f);
    }
    CHECK(r.contributors ==
          std::vector<uint64_t>(ref.contributors.begin(), ref.contributors.end()));
    REQUIRE(r.follows.size() == ref.follows.size());
    for (size_t i = 0; i < ref.follows.size(); ++i) {
      INFO("run " << i);
      REQUIRE(r.follows[i].size() == ref.follows[i].size());
      for (size_t k = 0; k < ref.follows[i].size(); ++k) {
        CHECK(r.follows[i][k].segment == ref.follows[i][k].first);
        CHECK(r.follows[i][k].fraction == Approx(ref.follows[i][k].second));
      }
    }
  }
}

}  // namespace
}  // namespace mira::shaping
