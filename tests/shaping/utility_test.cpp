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
  // low: directions one turn apart (d_a ± 1 mod 4 = d_m), without the cell-and-action match.
  CHECK(Similarity(MakeStep(5, 5, 0, 0), node, l) == 0.4);  // another cell
  CHECK(Similarity(MakeStep(5, 5, 2, 1), node, l) == 0.4);
  CHECK(Similarity(MakeStep(3, 2, 2, 5), node, l) == 0.4);  // same cell, another action
  CHECK(Similarity(MakeStep(3, 2, 0, 0), node, l) == 0.4);
  // none: the same direction or opposite ones without the cell-and-action match (the paper's
  // low level is for a direction one turn off only).
  CHECK(Similarity(MakeStep(5, 5, 1, 2), node, l) == 0.0);  // another cell, same direction
  CHECK(Similarity(MakeStep(3, 2, 1, 0), node, l) == 0.0);  // same cell and direction, other action
  CHECK(Similarity(MakeStep(3, 5, 1, 2), node, l) == 0.0);  // same column only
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
  CHECK(Similarity(MakeStep(2, 1, 1, 2), node, l) == 0.1);
  CHECK(Similarity(MakeStep(2, 1, 0, 2), node, l) == 0.0);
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

TEST_CASE("EpisodeStages carries an episode's highest stage across batches", "[shaping][utility]") {
  const Subgoal s0 = MakeSubgoal(0, Entity::kKey, Phase::kNavigate);
  const Subgoal s1 = MakeSubgoal(1, Entity::kKey, Phase::kPickup);
  const Subgoal s3 = MakeSubgoal(3, Entity::kDoor, Phase::kToggle);
  const Step any = MakeStep(1, 1, 0, 2);
  EpisodeStages stages(3);
  CHECK(stages.Reached() == std::vector<int>{-1, -1, -1});
  // Batch 1. env 0: reaches stage 3, drops back to 1 and ends (its highest is 3); a new
  // episode starts. env 1: stage 1, still running. env 2: no steps.
  TraceData a;
  a.Add(0, 0, 7, s0, any);
  a.Add(0, 1, 7, s1, any);
  a.Add(0, 2, 7, s3, any);
  a.Add(0, 3, 7, s1, any, StepEnd::kTruncated);
  a.Add(0, 0, 8, s0, any);
  a.Add(1, 0, 9, s0, any);
  a.Add(1, 1, 9, s1, any);
  const AgentTrace ta = a.View();
  const std::vector<PhaseRun> ra = PhaseRuns(ta);
  std::vector<EpisodeStages::Ended> ended = stages.Add(ta, ra);
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].level == 7);
  CHECK(ended[0].stage == 3);
  CHECK(stages.Reached() == std::vector<int>{0, 1, -1});
  // Batch 2. env 0 goes on at stage 0 and ends (0); env 1 goes on at stage 0 (a key dropped)
  // and ends: its highest, 1, was reached in the batch before.
  TraceData b;
  b.Add(0, 1, 8, s0, any, StepEnd::kTerminated);
  b.Add(1, 2, 9, s0, any);
  b.Add(1, 3, 9, s0, any, StepEnd::kTruncated);
  b.Add(2, 0, 4, s3, any);
  const AgentTrace tb = b.View();
  ended = stages.Add(tb, PhaseRuns(tb));
  REQUIRE(ended.size() == 2);
  CHECK(ended[0].level == 8);
  CHECK(ended[0].stage == 0);
  CHECK(ended[1].level == 9);
  CHECK(ended[1].stage == 1);
  CHECK(stages.Reached() == std::vector<int>{-1, -1, 3});
  // A restored tracker goes on where the saved one was.
  EpisodeStages restored(3);
  restored.Restore(stages.Reached());
  TraceData c;
  c.Add(2, 1, 4, s0, any, StepEnd::kTruncated);
  const AgentTrace tc = c.View();
  ended = restored.Add(tc, PhaseRuns(tc));
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].stage == 3);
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
  d.Add(1, 1, 6, key, MakeStep(1, 1, 3, 1));  // low: 0.4; segment 2: same direction, 0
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
  const bool one_turn =
      (a.state.dir + 1) % 4 == m.state.dir || (a.state.dir + 3) % 4 == m.state.dir;
  return one_turn ? l.low : 0.0;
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

// Goals k0..k<n-1> (n drawn from [1, 5)) with random token sets drawn from `pool`; returns n.
template <typename Uniform>
int AddRandomGoals(memory::Graph& g, const std::vector<std::string>& pool, Uniform& uniform) {
  const int num_goals = uniform(1, 5);
  for (int k = 0; k < num_goals; ++k) {
    memory::GoalNode n;
    n.id = fmt::format("k{}", k);
    n.text = n.id;
    for (const std::string& t : pool) {
      if (uniform(0, 3) == 0) n.tokens |= *memory::TokenBit(t);
    }
    g.AddGoal(n);
  }
  return num_goals;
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
    const int num_goals = AddRandomGoals(g, token_pool, uniform);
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

// ---- Unfold alignment and target-frame segments.

memory::Segment TargetSegment(uint64_t id, uint64_t origin, int anchor, const std::string& zeta,
                              double c, double r_hat, const std::vector<Step>& offsets) {
  memory::Segment s = MakeSegment(id, origin, zeta, c, r_hat, offsets);
  s.frame = memory::Frame::kTarget;
  s.anchor = anchor;
  return s;
}

Subgoal WithTarget(Subgoal s, int x, int y) {
  s.target = {x, y};
  return s;
}

TEST_CASE("unfold alignment credits the steps partway along a segment, tail alignment does not",
          "[shaping][utility]") {
  memory::Graph g = HandGraph();
  // Level 5, go to the key along row 1: c r_hat = 0.5.
  g.Insert(MakeSegment(
      1, 5, "k0", 1.0, 0.5,
      {MakeStep(1, 1, 0, 2), MakeStep(2, 1, 0, 2), MakeStep(3, 1, 0, 2), MakeStep(4, 1, 0, 2)}));
  const Subgoal key = MakeSubgoal(0, Entity::kKey, Phase::kNavigate);
  TraceData d;
  // The agent walks the segment's first two cells, then turns off it and times out: its run
  // never ends the way the segment ends.
  d.Add(0, 0, 5, key, MakeStep(1, 1, 0, 2));  // on the segment, same action: 0.5
  d.Add(0, 1, 5, key, MakeStep(2, 1, 1, 2));  // on it, another direction: mid 0.7 * 0.5
  d.Add(0, 2, 5, key, MakeStep(2, 1, 1, 1));  // the same cell again: already paired, 0
  d.Add(0, 3, 5, key, MakeStep(2, 2, 1, 2));  // off the segment: 0
  d.Add(0, 4, 5, key, MakeStep(2, 3, 1, 2), StepEnd::kTruncated);  // off: 0
  const AgentTrace trace = d.View();
  const std::vector<PhaseRun> runs = PhaseRuns(trace);
  REQUIRE(runs.size() == 1);
  UtilityOptions unfold;
  const UtilityResult r = ComputeUtility(g, trace, runs, unfold);
  const std::vector<double> expected = {0.5, 0.35, 0.0, 0.0, 0.0};
  for (size_t t = 0; t < expected.size(); ++t) {
    INFO("step " << t);
    CHECK(r.u[t] == Approx(expected[t]).margin(1e-6));
  }
  CHECK(r.contributors == std::vector<uint64_t>{1});
  // Two of the run's steps share the segment's cell and action, of min(5, 4) aligned.
  REQUIRE(r.follows[0].size() == 1);
  CHECK(r.follows[0][0].fraction == Approx(0.5));

  // Tail alignment pairs the run's last four steps with the segment's four: no cell matches,
  // so only the low level for directions one turn off is left.
  UtilityOptions tail = unfold;
  tail.alignment = Alignment::kTail;
  tail.similarity.low = 0.0;
  const UtilityResult rt = ComputeUtility(g, trace, runs, tail);
  for (float u : rt.u) CHECK(u == 0.0f);
}

TEST_CASE("a target-frame segment guides every level where its stage's target lies elsewhere",
          "[shaping][utility]") {
  memory::Graph g = HandGraph();
  // Recorded on level 5, anchored at stage 0 (go to the key): two steps ahead of the key, then
  // one step ahead of it, facing east. c r_hat = 0.8.
  g.Insert(TargetSegment(1, 5, 0, "k0", 1.0, 0.8, {MakeStep(-2, 0, 0, 2), MakeStep(-1, 0, 0, 3)}));
  // A level-frame segment of level 5 at the same cells: it must not act on level 9.
  g.Insert(MakeSegment(2, 5, "k0", 1.0, 1.0, {MakeStep(3, 3, 0, 2)}));
  const Subgoal key_at_5_3 = WithTarget(MakeSubgoal(0, Entity::kKey, Phase::kNavigate), 5, 3);
  const Subgoal door = WithTarget(MakeSubgoal(2, Entity::kDoor, Phase::kNavigate), 5, 3);
  TraceData d;
  // Level 9, key at (5, 3): the agent at (3, 3) facing east is two steps ahead of it.
  d.Add(0, 0, 9, key_at_5_3, MakeStep(3, 3, 0, 2));  // offset (-2, 0), same action: 0.8
  d.Add(0, 1, 9, key_at_5_3, MakeStep(4, 3, 0, 3));  // offset (-1, 0), same action: 0.8
  d.Add(0, 2, 9, key_at_5_3, MakeStep(4, 4, 0, 3), StepEnd::kTruncated);  // offset (-1, 1): 0
  // Another env in another stage whose target is at the same cell: the anchor differs.
  d.Add(1, 0, 9, door, MakeStep(3, 3, 0, 2), StepEnd::kTruncated);
  const AgentTrace trace = d.View();
  const std::vector<PhaseRun> runs = PhaseRuns(trace);
  REQUIRE(runs.size() == 2);
  for (const Alignment a : {Alignment::kUnfold, Alignment::kTail}) {
    INFO(AlignmentName(a));
    UtilityOptions o;
    o.alignment = a;
    o.similarity.low = 0.0;
    const UtilityResult r = ComputeUtility(g, trace, runs, o);
    if (a == Alignment::kUnfold) {
      CHECK(r.u[0] == Approx(0.8));
      CHECK(r.u[1] == Approx(0.8));
      CHECK(r.u[2] == 0.0f);
    } else {
      // The run's last two steps against the segment's two: (-1, 0) vs (-2, 0), then (-1, 1)
      // vs (-1, 0): neither shares a cell.
      CHECK(r.u[1] == 0.0f);
      CHECK(r.u[2] == 0.0f);
    }
    CHECK(r.u[3] == 0.0f);
    CHECK(std::find(r.contributors.begin(), r.contributors.end(), 2) == r.contributors.end());
  }
}

TEST_CASE("goal alignment leaves colours out unless asked to", "[shaping][utility]") {
  memory::Graph g;
  for (const auto& [id, text] : std::vector<std::pair<std::string, std::string>>{
           {"k0", "open the blue door"}, {"k1", "open the red door"}}) {
    memory::GoalNode n;
    n.id = id;
    n.text = text;
    n.tokens = memory::ParseSubgoalTokens(text);
    g.AddGoal(n);
  }
  g.Insert(MakeSegment(1, 3, "k0", 1.0, 1.0, {MakeStep(2, 2, 0, 5)}));
  TraceData d;
  d.Add(0, 0, 3, MakeSubgoal(1, Entity::kDoor, Phase::kToggle, env::kRed), MakeStep(2, 2, 0, 5),
        StepEnd::kTruncated);
  const AgentTrace trace = d.View();
  const std::vector<PhaseRun> runs = PhaseRuns(trace);
  UtilityOptions o;
  // {door, toggle} against {door, toggle}: rho 1.
  CHECK(ComputeUtility(g, trace, runs, o).u[0] == Approx(1.0));
  // {door, red, toggle} against {door, blue, toggle}: rho 2/4.
  o.colour_tokens = true;
  CHECK(ComputeUtility(g, trace, runs, o).u[0] == Approx(0.5));
}

// Unfold alignment as its definition reads: every step against the first stored step of every
// candidate segment at the same cell in that segment's frame after the last one the run was
// paired with.
RefResult RefUnfold(const memory::Graph& g, const TraceData& d, const SimilarityLevels& l,
                    bool colour_tokens) {
  RefResult out;
  out.u.assign(d.actions.size(), 0.0);
  const TokenSet mask = colour_tokens ? ~TokenSet{0} : ~memory::ColourTokenMask();
  for (const auto& [begin, end] : RefRuns(d)) {
    const uint64_t level = d.levels[begin];
    const TokenSet run_tokens = memory::SubgoalTokenSet(d.subgoals[begin]) & mask;
    std::map<uint64_t, int> matches;  // segments met, by id: steps with its cell and action
    std::map<uint64_t, int> last;     // the last segment step each was paired with
    for (int t = begin; t < end; ++t) {
      const Subgoal& sub = d.subgoals[t];
      for (const memory::Segment& m : g.Segments()) {
        Step agent{d.states[t], d.actions[t]};
        if (m.frame == memory::Frame::kTarget) {
          if (sub.target.x < 0 || m.anchor != sub.stage) continue;
          agent.state.x -= sub.target.x;
          agent.state.y -= sub.target.y;
        } else if (m.level && *m.level != level) {
          continue;
        }
        const memory::GoalNode* goal = g.FindGoal(m.zeta);
        const double rho = RefJaccard(run_tokens, goal ? goal->tokens & mask : 0);
        // Met: the run stood on one of its cells.
        for (const Step& ref : m.steps) {
          if (ref.state.x == agent.state.x && ref.state.y == agent.state.y) {
            matches.try_emplace(m.id, 0);
          }
        }
        const int from = last.count(m.id) ? last[m.id] + 1 : 0;
        for (int j = from; j < static_cast<int>(m.steps.size()); ++j) {
          const Step& ref = m.steps[static_cast<size_t>(j)];
          if (ref.state.x != agent.state.x || ref.state.y != agent.state.y) continue;
          last[m.id] = j;
          matches[m.id] += agent.action == ref.action ? 1 : 0;
          const double u = m.confidence * m.r_hat * rho * RefSimilarity(agent, ref, l);
          out.u[t] = std::max(out.u[t], u);
          if (u > 0.0) out.contributors.insert(m.id);
          break;
        }
      }
    }
    auto& follows = out.follows.emplace_back();
    for (const auto& [id, count] : matches) {
      const int n = std::min<int>(end - begin, static_cast<int>(g.FindSegment(id)->steps.size()));
      follows.push_back({id, static_cast<double>(count) / n});
    }
  }
  return out;
}

TEST_CASE("unfold ComputeUtility matches a brute-force reference with target-frame segments",
          "[shaping][utility]") {
  const std::vector<std::string> token_pool = {"key",      "door",   "goal",   "yellow", "red",
                                               "navigate", "pickup", "toggle", "reach"};
  for (uint64_t seed = 0; seed < 300; ++seed) {
    core::Rng rng(core::DeriveSeed(seed, "utility_unfold_test"));
    const auto uniform = [&](int lo, int hi) { return static_cast<int>(rng.UniformInt(lo, hi)); };
    // Stage k's target lies at (k, 3 - k) on even levels and at (3 - k, k) on odd ones;
    // stage 3 has none (a drop).
    const auto target = [](int stage, uint64_t level) -> env::Pos {
      if (stage == 3) return {-1, -1};
      return level % 2 == 0 ? env::Pos{stage, 3 - stage} : env::Pos{3 - stage, stage};
    };
    const std::vector<Subgoal> plan = {MakeSubgoal(0, Entity::kKey, Phase::kNavigate),
                                       MakeSubgoal(1, Entity::kKey, Phase::kPickup),
                                       MakeSubgoal(2, Entity::kDoor, Phase::kNavigate, env::kRed),
                                       MakeSubgoal(3, Entity::kBall, Phase::kDrop)};
    memory::Graph g;
    const int num_goals = AddRandomGoals(g, token_pool, uniform);
    const int num_segments = uniform(0, 8);
    for (int k = 0; k < num_segments; ++k) {
      const bool in_target_frame = uniform(0, 2) == 0;
      std::vector<Step> steps;
      const int len = uniform(1, 6);
      for (int j = 0; j < len; ++j) {
        const int lo = in_target_frame ? -3 : 0;
        // Repeated cells on purpose: a segment may pass a cell twice.
        steps.push_back(MakeStep(uniform(lo, 4), uniform(lo, 4), uniform(0, 4), uniform(0, 3)));
      }
      const int level = uniform(-1, 3);
      const std::string zeta = fmt::format("k{}", uniform(0, num_goals + 1));
      const double c = uniform(0, 4) == 0 ? 0.0 : rng.UniformDouble();
      const double r_hat = uniform(0, 4) == 0 ? 1.0 : rng.UniformDouble();
      if (in_target_frame) {
        g.Insert(TargetSegment(0, static_cast<uint64_t>(std::max(level, 0)), uniform(0, 4), zeta, c,
                               r_hat, steps));
      } else {
        g.Insert(MakeSegment(0, level < 0 ? std::nullopt : std::optional<uint64_t>(level), zeta, c,
                             r_hat, steps));
      }
    }
    TraceData d;
    const int num_envs = uniform(1, 4);
    for (int e = 0; e < num_envs; ++e) {
      int episode_step = 0;
      int stage = uniform(0, 4);
      uint64_t level = static_cast<uint64_t>(uniform(0, 3));
      const int len = uniform(1, 16);
      for (int t = 0; t < len; ++t) {
        StepEnd end = StepEnd::kNone;
        const int roll = uniform(0, 12);
        if (roll == 0) end = StepEnd::kTerminated;
        if (roll == 1) end = StepEnd::kTruncated;
        const env::Pos p = target(stage, level);
        d.Add(e, episode_step, level, WithTarget(plan[static_cast<size_t>(stage)], p.x, p.y),
              MakeStep(uniform(0, 4), uniform(0, 4), uniform(0, 4), uniform(0, 3)), end);
        ++episode_step;
        if (uniform(0, 4) == 0) stage = std::min(3, stage + 1);
        if (end != StepEnd::kNone) {
          episode_step = 0;
          stage = 0;
          level = static_cast<uint64_t>(uniform(0, 3));
        }
      }
    }
    UtilityOptions o;
    o.similarity.use_direction = uniform(0, 4) != 0;
    o.colour_tokens = uniform(0, 2) == 0;
    if (uniform(0, 2) == 0) o.similarity.low = 0.0;
    INFO("seed " << seed);
    const AgentTrace trace = d.View();
    const std::vector<PhaseRun> runs = PhaseRuns(trace);
    const UtilityResult r = ComputeUtility(g, trace, runs, o);
    const RefResult ref = RefUnfold(g, d, o.similarity, o.colour_tokens);
    REQUIRE(r.u.size() == ref.u.size());
    for (size_t t = 0; t < ref.u.size(); ++t) {
      INFO("step " << t);
      CHECK(r.u[t] == Approx(ref.u[t]).margin(1e-6));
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
