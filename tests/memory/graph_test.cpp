// The Evolving-Memory-Graph maintenance: Offer (add, replace, re-validate), Touch, the episode
// clocks and Prune, by hand and against a slow reference model of the documented rules.
#include "mira/memory/graph.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "mira/core/check.h"
#include "mira/core/rng.h"
#include "mira/env/minigrid.h"

namespace mira::memory {
namespace {

// A segment of `length` steps whose first step's x marks its content.
Segment MakeSegment(std::optional<uint64_t> level, const std::string& zeta, double r_hat,
                    double confidence, Source source, int mark = 0, int length = 2) {
  Segment s;
  s.level = level;
  s.zeta = zeta;
  s.r_hat = r_hat;
  s.confidence = confidence;
  s.source = source;
  for (int k = 0; k < length; ++k) {
    Step st;
    st.state.x = k == 0 ? mark : k;
    st.state.y = 1;
    st.action = 2;
    s.steps.push_back(st);
  }
  return s;
}

// A graph with a final goal g0 and subgoals k0, k1.
Graph WithGoals() {
  Graph g;
  GoalNode goal;
  goal.id = "g0";
  goal.text = "reach the goal";
  goal.tokens = ParseSubgoalTokens(goal.text);
  goal.final_goal = true;
  goal.subgoals = {"k0", "k1"};
  g.AddGoal(goal);
  GoalNode k0;
  k0.id = "k0";
  k0.text = "pick up the key";
  k0.tokens = ParseSubgoalTokens(k0.text);
  g.AddGoal(k0);
  GoalNode k1;
  k1.id = "k1";
  k1.text = "open the door";
  k1.tokens = ParseSubgoalTokens(k1.text);
  g.AddGoal(k1);
  return g;
}

MaintenanceOptions Window(int64_t w, int64_t max_nodes = 0) {
  MaintenanceOptions o;
  o.prune_window = w;
  o.max_nodes = max_nodes;
  return o;
}

std::vector<uint64_t> Ids(const Graph& g) {
  std::vector<uint64_t> ids;
  for (const Segment& s : g.Segments()) ids.push_back(s.id);
  return ids;
}

TEST_CASE("an offer for a new (level, subgoal) adds a node with a fresh access record",
          "[memory][graph]") {
  Graph g = WithGoals();
  const MaintenanceOptions o;
  g.CountEpisode(3);
  g.CountEpisode(3);
  g.CountEpisode(5);
  Segment c = MakeSegment(3, "k0", 0.6, 0.8, Source::kOfflineLlm, 9);
  c.id = 77;
  c.accesses = 5;
  c.last_access = 40;
  c.created = 40;
  CHECK(g.Offer(c, false, o) == OfferResult::kAdded);
  REQUIRE(g.Segments().size() == 1);
  const Segment& s = g.Segments()[0];
  CHECK(s.id == 1);  // ids come from the graph, not the candidate
  CHECK(s.zeta == "k0");
  CHECK(s.level == std::optional<uint64_t>(3));
  CHECK(s.r_hat == 0.6);
  CHECK(s.confidence == 0.8);
  CHECK(s.source == Source::kOfflineLlm);
  CHECK(s.accesses == 0);
  CHECK(s.last_access == -1);
  CHECK(s.created == 2);  // level 3's clock
  CHECK(s.steps[0].state.x == 9);
  CHECK(g.Counters().added == 1);

  // The same subgoal on another level, or on any level, is another node.
  CHECK(g.Offer(MakeSegment(5, "k0", 0.1, 1.0, Source::kAgent), false, o) == OfferResult::kAdded);
  CHECK(g.Offer(MakeSegment(std::nullopt, "k0", 0.1, 1.0, Source::kAgent), false, o) ==
        OfferResult::kAdded);
  CHECK(g.Offer(MakeSegment(3, "k1", 0.1, 1.0, Source::kAgent), false, o) == OfferResult::kAdded);
  CHECK(Ids(g) == std::vector<uint64_t>{1, 2, 3, 4});
  CHECK(g.FindSegment(2)->created == 1);  // level 5's clock
  CHECK(g.FindSegment(3)->created == 3);  // the episode clock
  CHECK(g.Counters().added == 4);
}

TEST_CASE("an offer replaces the best node only when its r_hat is strictly higher",
          "[memory][graph]") {
  Graph g = WithGoals();
  const MaintenanceOptions o;
  g.Offer(MakeSegment(1, "k0", 0.5, 0.9, Source::kOfflineLlm, 1), false, o);

  // Equal r_hat: kept as it was.
  CHECK(g.Offer(MakeSegment(1, "k0", 0.5, 0.2, Source::kOnlineLlm, 2), false, o) ==
        OfferResult::kKept);
  CHECK(g.Segments()[0].steps[0].state.x == 1);
  CHECK(g.Segments()[0].confidence == 0.9);
  // Lower r_hat: kept.
  CHECK(g.Offer(MakeSegment(1, "k0", 0.4, 1.0, Source::kOnlineLlm, 3), false, o) ==
        OfferResult::kKept);
  CHECK(g.Segments()[0].steps[0].state.x == 1);

  // Higher r_hat: the node takes the candidate's steps, r_hat, confidence (even a lower one) and
  // source, and keeps its id and access record.
  g.Touch(1);
  Segment better = MakeSegment(1, "k0", 0.75, 0.3, Source::kOnlineLlm, 4, 5);
  CHECK(g.Offer(better, false, o) == OfferResult::kReplaced);
  REQUIRE(g.Segments().size() == 1);
  const Segment& s = g.Segments()[0];
  CHECK(s.id == 1);
  CHECK(s.steps == better.steps);
  CHECK(s.r_hat == 0.75);
  CHECK(s.confidence == 0.3);
  CHECK(s.source == Source::kOnlineLlm);
  CHECK(s.accesses == 1);
  CHECK(g.Counters().replaced == 1);
  CHECK(g.Counters().added == 1);
  CHECK(g.Counters().validated == 0);
}

TEST_CASE("an offer replaces the highest r_hat node of several for the subgoal",
          "[memory][graph]") {
  Graph g = WithGoals();
  g.Insert(MakeSegment(1, "k0", 0.3, 1.0, Source::kOfflineLlm, 1));
  g.Insert(MakeSegment(1, "k0", 0.6, 1.0, Source::kOfflineLlm, 2));
  g.Insert(MakeSegment(1, "k0", 0.6, 1.0, Source::kOfflineLlm, 3));  // a tie: the first wins
  g.Insert(MakeSegment(2, "k0", 0.9, 1.0, Source::kOfflineLlm, 4));
  CHECK(g.Best(1, "k0")->id == 2);
  CHECK(g.Best(2, "k0")->id == 4);
  CHECK(g.Best(std::nullopt, "k0") == nullptr);
  CHECK(g.Best(1, "k1") == nullptr);
  // Beats the best (0.6) on level 1; would not beat level 2's 0.9, which is not its node.
  CHECK(g.Offer(MakeSegment(1, "k0", 0.7, 0.5, Source::kOnlineLlm, 5), false, {}) ==
        OfferResult::kReplaced);
  CHECK(g.FindSegment(1)->steps[0].state.x == 1);
  CHECK(g.FindSegment(2)->steps[0].state.x == 5);
  CHECK(g.FindSegment(3)->steps[0].state.x == 3);
  CHECK(g.FindSegment(4)->steps[0].state.x == 4);
  // 0.65 beats segments 1 and 3 but not the best, now 0.7.
  CHECK(g.Offer(MakeSegment(1, "k0", 0.65, 0.5, Source::kOnlineLlm, 6), false, {}) ==
        OfferResult::kKept);
}

TEST_CASE("an agent candidate that revalidates raises the node's confidence by delta_c up to 1",
          "[memory][graph]") {
  Graph g = WithGoals();
  MaintenanceOptions o;
  o.delta_c = 0.25;
  g.Offer(MakeSegment(1, "k0", 0.8, 0.5, Source::kOfflineLlm, 1), false, o);

  // A worse agent segment that followed the node: the node stays, more confident.
  CHECK(g.Offer(MakeSegment(1, "k0", 0.2, 1.0, Source::kAgent, 2), true, o) ==
        OfferResult::kValidated);
  CHECK(g.Segments()[0].confidence == Approx(0.75));
  CHECK(g.Segments()[0].steps[0].state.x == 1);
  CHECK(g.Segments()[0].source == Source::kOfflineLlm);
  CHECK(g.Offer(MakeSegment(1, "k0", 0.2, 1.0, Source::kAgent, 2), true, o) ==
        OfferResult::kValidated);
  CHECK(g.Segments()[0].confidence == 1.0);  // 1.0, not 1.25
  CHECK(g.Offer(MakeSegment(1, "k0", 0.2, 1.0, Source::kAgent, 2), true, o) ==
        OfferResult::kValidated);
  CHECK(g.Segments()[0].confidence == 1.0);
  CHECK(g.Counters().validated == 3);

  // Not revalidating: nothing changes.
  CHECK(g.Offer(MakeSegment(1, "k0", 0.2, 0.1, Source::kAgent, 2), false, o) == OfferResult::kKept);
  CHECK(g.Segments()[0].confidence == 1.0);
  CHECK(g.Counters().validated == 3);

  // A better agent segment that revalidates: replaced with its confidence, then raised.
  CHECK(g.Offer(MakeSegment(1, "k0", 0.9, 0.5, Source::kAgent, 3), true, o) ==
        OfferResult::kReplaced);
  CHECK(g.Segments()[0].confidence == Approx(0.75));
  CHECK(g.Segments()[0].source == Source::kAgent);
  CHECK(g.Counters().validated == 4);
  CHECK(g.Counters().replaced == 1);
  CHECK(g.Offer(MakeSegment(1, "k0", 0.95, 0.95, Source::kAgent, 4), true, o) ==
        OfferResult::kReplaced);
  CHECK(g.Segments()[0].confidence == 1.0);  // 0.95 + 0.25 capped

  // A new node is only added, never validated at once.
  CHECK(g.Offer(MakeSegment(2, "k0", 0.9, 0.5, Source::kAgent, 5), true, o) == OfferResult::kAdded);
  CHECK(g.Best(2, "k0")->confidence == 0.5);
  CHECK(g.Counters().validated == 5);
}

TEST_CASE("candidates from an LLM never revalidate a node", "[memory][graph]") {
  for (Source source : {Source::kOfflineLlm, Source::kOnlineLlm}) {
    Graph g = WithGoals();
    const MaintenanceOptions o;
    g.Offer(MakeSegment(1, "k0", 0.8, 0.5, Source::kAgent, 1), false, o);
    CHECK(g.Offer(MakeSegment(1, "k0", 0.2, 1.0, source, 2), true, o) == OfferResult::kKept);
    CHECK(g.Segments()[0].confidence == 0.5);
    CHECK(g.Offer(MakeSegment(1, "k0", 0.9, 0.6, source, 3), true, o) == OfferResult::kReplaced);
    CHECK(g.Segments()[0].confidence == 0.6);
    CHECK(g.Counters().validated == 0);
  }
}

TEST_CASE("a segment is pruned exactly W episodes after its creation on its clock",
          "[memory][graph]") {
  for (int64_t w : {1, 3, 10}) {
    Graph g = WithGoals();
    g.Offer(MakeSegment(4, "k0", 0.5, 1.0, Source::kAgent), false, {});
    for (int64_t e = 1; e < w; ++e) {
      g.CountEpisode(4);
      CHECK(g.Prune(Window(w)) == 0);
      CHECK(g.Segments().size() == 1);
    }
    g.CountEpisode(4);  // now W episodes old
    CHECK(g.Prune(Window(w)) == 1);
    CHECK(g.Segments().empty());
    CHECK(g.Counters().pruned == 1);
  }
}

TEST_CASE("new nodes are exempt from pruning until they are one window old", "[memory][graph]") {
  Graph g = WithGoals();
  for (int e = 0; e < 50; ++e) g.CountEpisode(2);
  g.Offer(MakeSegment(2, "k0", 0.5, 1.0, Source::kAgent), false, {});
  CHECK(g.Segments()[0].created == 50);
  for (int e = 0; e < 9; ++e) g.CountEpisode(2);
  CHECK(g.Prune(Window(10)) == 0);
  g.CountEpisode(2);
  CHECK(g.Prune(Window(10)) == 1);
}

TEST_CASE("episodes on other levels do not age a level's segment", "[memory][graph]") {
  Graph g = WithGoals();
  g.Offer(MakeSegment(1, "k0", 0.5, 1.0, Source::kAgent), false, {});
  for (int e = 0; e < 100; ++e) {
    g.CountEpisode(2);
    g.CountEpisode(3);
  }
  CHECK(g.EpisodeClock() == 200);
  CHECK(g.LevelClock(1) == 0);
  CHECK(g.LevelClock(2) == 100);
  CHECK(g.LevelClock(99) == 0);
  CHECK(g.ClockFor(g.Segments()[0]) == 0);
  CHECK(g.Prune(Window(5)) == 0);
  for (int e = 0; e < 4; ++e) g.CountEpisode(1);
  CHECK(g.Prune(Window(5)) == 0);
  g.CountEpisode(1);
  CHECK(g.Prune(Window(5)) == 1);
}

TEST_CASE("segments of any level age on every episode", "[memory][graph]") {
  Graph g = WithGoals();
  g.Offer(MakeSegment(std::nullopt, "k0", 0.5, 1.0, Source::kAgent), false, {});
  g.CountEpisode(1);
  g.CountEpisode(2);
  CHECK(g.ClockFor(g.Segments()[0]) == 2);
  CHECK(g.Prune(Window(3)) == 0);
  g.CountEpisode(3);
  CHECK(g.Prune(Window(3)) == 1);
}

// A target-frame segment anchored at plan stage `anchor`, recorded on level 0.
Segment TargetSegment(const std::string& zeta, int anchor) {
  Segment s = MakeSegment(0, zeta, 1.0, 1.0, Source::kOfflineLlm);
  s.frame = Frame::kTarget;
  s.anchor = anchor;
  return s;
}

TEST_CASE("a target-frame segment ages only on episodes that reach its plan stage",
          "[memory][graph]") {
  Graph g = WithGoals();
  g.AddNode(TargetSegment("k1", 3));  // opening the door: stage 3
  // 200 episodes that never get past stage 2 (the key, not the door): nothing ages.
  for (int e = 0; e < 200; ++e) g.CountEpisode(static_cast<uint64_t>(e % 7), 2);
  CHECK(g.EpisodeClock() == 200);
  CHECK(g.StageClock(2) == 200);
  CHECK(g.StageClock(0) == 200);  // an episode that reached stage 2 passed 0 and 1
  CHECK(g.StageClock(3) == 0);
  CHECK(g.ClockFor(g.Segments()[0]) == 0);
  CHECK(g.Prune(Window(100)) == 0);
  // Episodes that reach stage 3 (or beyond) without using it do.
  for (int e = 0; e < 99; ++e) g.CountEpisode(1, e % 2 == 0 ? 3 : 4);
  CHECK(g.StageClock(3) == 99);
  CHECK(g.Prune(Window(100)) == 0);
  g.CountEpisode(1, 3);
  CHECK(g.Prune(Window(100)) == 1);
}

TEST_CASE("a touch restarts a target-frame segment's window on its stage clock",
          "[memory][graph]") {
  Graph g = WithGoals();
  g.AddNode(TargetSegment("k1", 1));
  for (int e = 0; e < 4; ++e) g.CountEpisode(0, 1);
  g.Touch(g.Segments()[0].id);
  CHECK(g.Segments()[0].last_access == 4);
  for (int e = 0; e < 4; ++e) g.CountEpisode(0, 1);
  CHECK(g.Prune(Window(5)) == 0);
  g.CountEpisode(0, 0);  // did not reach stage 1: no opportunity, no ageing
  CHECK(g.Prune(Window(5)) == 0);
  g.CountEpisode(0, 5);
  CHECK(g.Prune(Window(5)) == 1);
}

TEST_CASE("with the episode clock a target-frame segment ages on every episode",
          "[memory][graph]") {
  Graph g = WithGoals();
  g.SetTargetClock(Graph::TargetClock::kEpisode);
  g.AddNode(TargetSegment("k1", 3));
  for (int e = 0; e < 9; ++e) g.CountEpisode(static_cast<uint64_t>(e), 0);
  CHECK(g.ClockFor(g.Segments()[0]) == 9);
  CHECK(g.Prune(Window(10)) == 0);
  g.CountEpisode(2);  // no stage known
  CHECK(g.Prune(Window(10)) == 1);
}

TEST_CASE("a touch records the access on the segment's clock and restarts its window",
          "[memory][graph]") {
  Graph g = WithGoals();
  g.Offer(MakeSegment(1, "k0", 0.5, 1.0, Source::kAgent), false, {});
  g.Offer(MakeSegment(std::nullopt, "k1", 0.5, 1.0, Source::kAgent), false, {});
  for (int e = 0; e < 4; ++e) g.CountEpisode(1);
  g.CountEpisode(2);
  g.Touch(1);
  g.Touch(1);
  g.Touch(2);
  CHECK(g.FindSegment(1)->accesses == 2);
  CHECK(g.FindSegment(1)->last_access == 4);  // level 1's clock
  CHECK(g.FindSegment(2)->accesses == 1);
  CHECK(g.FindSegment(2)->last_access == 5);  // the episode clock
  for (int e = 0; e < 5; ++e) g.CountEpisode(1);
  // Segment 1: 5 episodes since its touch, pruned at W = 5; segment 2: 5 as well.
  CHECK(g.Prune(Window(6)) == 0);
  CHECK(g.Prune(Window(5)) == 2);
  CHECK_THROWS_AS(g.Touch(1), core::InternalError);
}

TEST_CASE("segments serving a final goal are never pruned by the window", "[memory][graph]") {
  Graph g = WithGoals();
  g.Offer(MakeSegment(1, "g0", 0.5, 1.0, Source::kAgent), false, {});
  g.Offer(MakeSegment(1, "k0", 0.5, 1.0, Source::kAgent), false, {});
  g.Offer(MakeSegment(std::nullopt, "g0", 0.5, 1.0, Source::kAgent), false, {});
  g.Offer(MakeSegment(1, "unknown", 0.5, 1.0, Source::kAgent), false, {});
  for (int e = 0; e < 1000; ++e) g.CountEpisode(1);
  CHECK(g.Prune(Window(10)) == 2);
  REQUIRE(g.Segments().size() == 2);
  CHECK(g.Segments()[0].zeta == "g0");
  CHECK(g.Segments()[1].zeta == "g0");
}

TEST_CASE("a window of 0 prunes nothing", "[memory][graph]") {
  Graph g = WithGoals();
  g.Offer(MakeSegment(1, "k0", 0.5, 1.0, Source::kAgent), false, {});
  for (int e = 0; e < 1000; ++e) g.CountEpisode(1);
  CHECK(g.Prune(Window(0)) == 0);
  CHECK(g.Segments().size() == 1);
}

TEST_CASE("max_nodes evicts the lowest confidence times r_hat, final-goal segments last",
          "[memory][graph]") {
  Graph g = WithGoals();
  // id: zeta, c * r_hat
  g.Insert(MakeSegment(1, "g0", 0.1, 0.5, Source::kAgent));   // 1: final, 0.05
  g.Insert(MakeSegment(1, "k0", 0.9, 1.0, Source::kAgent));   // 2: 0.9
  g.Insert(MakeSegment(2, "k1", 0.5, 0.5, Source::kAgent));   // 3: 0.25
  g.Insert(MakeSegment(3, "k0", 0.5, 0.4, Source::kAgent));   // 4: 0.2
  g.Insert(MakeSegment(4, "k1", 0.25, 1.0, Source::kAgent));  // 5: 0.25 (tie with 3)
  g.Insert(MakeSegment(5, "g0", 1.0, 1.0, Source::kAgent));   // 6: final, 1.0
  const auto after = [&](int64_t cap) {
    Graph copy = g;
    const int64_t gone = copy.Prune(Window(0, cap));
    CHECK(gone == static_cast<int64_t>(g.Segments().size() - copy.Segments().size()));
    CHECK(copy.Counters().pruned == gone);
    // The survivors are the segments they were, not just their ids.
    for (const Segment& kept : copy.Segments()) {
      const Segment* original = g.FindSegment(kept.id);
      REQUIRE(original != nullptr);
      INFO("cap " << cap << ", segment " << kept.id);
      CHECK(kept.zeta == original->zeta);
      CHECK(kept.level == original->level);
      CHECK(kept.steps == original->steps);
      CHECK(kept.r_hat == original->r_hat);
      CHECK(kept.confidence == original->confidence);
    }
    return Ids(copy);
  };
  CHECK(after(6) == std::vector<uint64_t>{1, 2, 3, 4, 5, 6});
  CHECK(after(10) == std::vector<uint64_t>{1, 2, 3, 4, 5, 6});
  CHECK(after(5) == std::vector<uint64_t>{1, 2, 3, 5, 6});  // 4 (0.2) first
  CHECK(after(4) == std::vector<uint64_t>{1, 2, 5, 6});     // then the lower id of the tie
  CHECK(after(3) == std::vector<uint64_t>{1, 2, 6});
  CHECK(after(2) == std::vector<uint64_t>{1, 6});  // final-goal segments go last
  CHECK(after(1) == std::vector<uint64_t>{6});
}

TEST_CASE("the window prunes before the cap evicts", "[memory][graph]") {
  Graph g = WithGoals();
  g.Offer(MakeSegment(1, "k0", 1.0, 1.0, Source::kAgent), false, {});  // 1: old, best score
  for (int e = 0; e < 10; ++e) g.CountEpisode(1);
  g.Offer(MakeSegment(1, "k1", 0.2, 1.0, Source::kAgent), false, {});  // 2: new
  g.Offer(MakeSegment(2, "k0", 0.3, 1.0, Source::kAgent), false, {});  // 3: new (level 2)
  // The window takes 1; then the cap of 1 takes the lower score, 2.
  CHECK(g.Prune(Window(10, 1)) == 2);
  CHECK(Ids(g) == std::vector<uint64_t>{3});
}

TEST_CASE("SetClocks restores the stage clocks", "[memory][graph]") {
  Graph g = WithGoals();
  g.SetClocks(12, {{3, 5}}, {{0, 12}, {1, 9}, {2, 4}});
  CHECK(g.StageClock(1) == 9);
  CHECK(g.StageClock(3) == 0);
  g.CountEpisode(3, 1);
  CHECK(g.StageClocks() == std::map<int, int64_t>{{0, 13}, {1, 10}, {2, 4}});
  g.AddNode(TargetSegment("k0", 2));
  CHECK(g.Segments()[0].created == 4);
}

TEST_CASE("SetClocks restores the episode and level clocks", "[memory][graph]") {
  Graph g = WithGoals();
  g.SetClocks(12, {{3, 5}, {4, 7}});
  CHECK(g.EpisodeClock() == 12);
  CHECK(g.LevelClock(3) == 5);
  CHECK(g.LevelClock(4) == 7);
  g.CountEpisode(3);
  CHECK(g.EpisodeClock() == 13);
  CHECK(g.LevelClock(3) == 6);
  CHECK(g.LevelClocks() == std::map<uint64_t, int64_t>{{3, 6}, {4, 7}});
  g.Offer(MakeSegment(4, "k0", 0.5, 1.0, Source::kAgent), false, {});
  CHECK(g.Segments()[0].created == 7);
}

TEST_CASE("goal nodes are found by id and tokens and subgoals are made once per token set",
          "[memory][graph]") {
  Graph g = WithGoals();
  CHECK(g.IsFinalGoal("g0"));
  CHECK_FALSE(g.IsFinalGoal("k0"));
  CHECK_FALSE(g.IsFinalGoal("nope"));
  CHECK(g.FindGoalByTokens(ParseSubgoalTokens("open the door"))->id == "k1");
  CHECK(g.EnsureSubgoal("toggle the door") == "k1");  // the same tokens
  const std::string id = g.EnsureSubgoal("go to the red door");
  CHECK(id == "k2");
  CHECK(g.FindGoal("k2")->text == "go to the red door");
  CHECK(g.EnsureSubgoal("walk to the red door") == "k2");
  // An env subgoal is found by its tokens, and a new one is named by its text.
  env::Subgoal red_door;
  red_door.entity = env::Entity::kDoor;
  red_door.colour = env::kRed;
  red_door.phase = env::Phase::kNavigate;
  CHECK(g.EnsureSubgoal(red_door) == "k2");
  env::Subgoal ball;
  ball.entity = env::Entity::kBall;
  ball.colour = env::kBlue;
  ball.phase = env::Phase::kPickup;
  CHECK(g.EnsureSubgoal(ball) == "k3");
  CHECK(g.FindGoal("k3")->text == env::SubgoalText(ball));
  CHECK(g.FindGoal("k3")->tokens == SubgoalTokenSet(ball));
  CHECK(g.EnsureSubgoal(env::SubgoalText(ball)) == "k3");
  GoalNode renamed = *g.FindGoal("k0");
  renamed.text = "grab the key";
  g.AddGoal(renamed);
  CHECK(g.Goals().size() == 5);
  CHECK(g.FindGoal("k0")->text == "grab the key");
}

TEST_CASE("ForLevel lists the level's segments, then those of any level", "[memory][graph]") {
  Graph g = WithGoals();
  g.Insert(MakeSegment(std::nullopt, "k0", 0.5, 1.0, Source::kAgent));  // 1
  g.Insert(MakeSegment(2, "k0", 0.5, 1.0, Source::kAgent));             // 2
  g.Insert(MakeSegment(1, "k0", 0.5, 1.0, Source::kAgent));             // 3
  g.Insert(MakeSegment(2, "k1", 0.5, 1.0, Source::kAgent));             // 4
  std::vector<uint64_t> ids;
  for (const Segment* s : g.ForLevel(2)) ids.push_back(s->id);
  CHECK(ids == std::vector<uint64_t>{2, 4, 1});
  ids.clear();
  for (const Segment* s : g.ForLevel(7)) ids.push_back(s->id);
  CHECK(ids == std::vector<uint64_t>{1});
}

// The documented maintenance rules, written out plainly over a list of records.
struct RefSegment {
  uint64_t id = 0;
  std::optional<uint64_t> level;
  std::string zeta;
  double r_hat = 0.0;
  double confidence = 0.0;
  Source source = Source::kAgent;
  int64_t accesses = 0;
  int64_t last_access = -1;
  int64_t created = 0;
  int mark = 0;
};

struct RefGraph {
  std::vector<RefSegment> segments;  // in id order
  uint64_t next_id = 1;
  int64_t episodes = 0;
  std::map<uint64_t, int64_t> level_episodes;
  GraphCounters counters;

  int64_t Clock(const RefSegment& s) const {
    if (!s.level) return episodes;
    const auto it = level_episodes.find(*s.level);
    return it == level_episodes.end() ? 0 : it->second;
  }

  OfferResult Offer(const RefSegment& c, bool revalidates, double delta_c) {
    RefSegment* best = nullptr;
    for (RefSegment& s : segments) {
      if (s.level == c.level && s.zeta == c.zeta && (best == nullptr || s.r_hat > best->r_hat)) {
        best = &s;
      }
    }
    if (best == nullptr) {
      RefSegment s = c;
      s.id = next_id++;
      s.accesses = 0;
      s.last_access = -1;
      s.created = Clock(s);
      segments.push_back(s);
      ++counters.added;
      return OfferResult::kAdded;
    }
    OfferResult result = OfferResult::kKept;
    if (c.r_hat > best->r_hat) {
      best->r_hat = c.r_hat;
      best->confidence = c.confidence;
      best->source = c.source;
      best->mark = c.mark;
      best->created = Clock(*best);  // new content: its inactivity window starts again
      ++counters.replaced;
      result = OfferResult::kReplaced;
    }
    if (c.source == Source::kAgent && revalidates) {
      best->confidence = std::min(1.0, best->confidence + delta_c);
      ++counters.validated;
      if (result == OfferResult::kKept) result = OfferResult::kValidated;
    }
    return result;
  }

  int64_t Prune(int64_t window, int64_t max_nodes) {
    const size_t before = segments.size();
    std::vector<RefSegment> kept;
    for (const RefSegment& s : segments) {
      const bool final_goal = s.zeta == "g0";
      const int64_t idle = Clock(s) - std::max(s.created, s.last_access);
      if (window > 0 && !final_goal && idle >= window) continue;
      kept.push_back(s);
    }
    // Evict one at a time: the non-final segment with the lowest c * r_hat (then lowest id);
    // final-goal segments only when nothing else is left.
    while (max_nodes > 0 && static_cast<int64_t>(kept.size()) > max_nodes) {
      size_t victim = 0;
      for (size_t i = 1; i < kept.size(); ++i) {
        const auto key = [](const RefSegment& s) {
          return std::make_tuple(s.zeta == "g0", s.confidence * s.r_hat, s.id);
        };
        if (key(kept[i]) < key(kept[victim])) victim = i;
      }
      kept.erase(kept.begin() + static_cast<std::ptrdiff_t>(victim));
    }
    segments = kept;
    counters.pruned += static_cast<int64_t>(before - segments.size());
    return static_cast<int64_t>(before - segments.size());
  }
};

void CheckSame(const Graph& g, const RefGraph& r) {
  REQUIRE(g.Segments().size() == r.segments.size());
  for (size_t i = 0; i < r.segments.size(); ++i) {
    const Segment& s = g.Segments()[i];
    const RefSegment& m = r.segments[i];
    INFO("segment " << m.id);
    CHECK(s.id == m.id);
    CHECK(s.level == m.level);
    CHECK(s.zeta == m.zeta);
    CHECK(s.r_hat == m.r_hat);
    CHECK(s.confidence == m.confidence);
    CHECK(s.source == m.source);
    CHECK(s.accesses == m.accesses);
    CHECK(s.last_access == m.last_access);
    CHECK(s.created == m.created);
    REQUIRE_FALSE(s.steps.empty());
    CHECK(s.steps[0].state.x == m.mark);
  }
  CHECK(g.NextId() == r.next_id);
  CHECK(g.EpisodeClock() == r.episodes);
  CHECK(g.LevelClocks() == r.level_episodes);
  CHECK(g.Counters().added == r.counters.added);
  CHECK(g.Counters().replaced == r.counters.replaced);
  CHECK(g.Counters().validated == r.counters.validated);
  CHECK(g.Counters().pruned == r.counters.pruned);
}

TEST_CASE("random offers, touches, episodes and prunes match a reference model",
          "[memory][graph]") {
  const std::vector<std::optional<uint64_t>> levels = {std::nullopt, 0, 1, 2};
  const std::vector<std::string> zetas = {"g0", "k0", "k1"};
  const std::vector<double> r_hats = {0.0, 0.25, 0.5, 0.75, 1.0};
  const std::vector<double> confidences = {0.0, 0.3, 0.55, 0.9, 1.0};
  const std::vector<Source> sources = {Source::kOfflineLlm, Source::kOnlineLlm, Source::kAgent};
  for (uint64_t seed = 0; seed < 200; ++seed) {
    core::Rng rng(seed);
    const auto pick = [&](const auto& v) {
      return v[static_cast<size_t>(rng.UniformInt(0, static_cast<int64_t>(v.size())))];
    };
    Graph g = WithGoals();
    RefGraph ref;
    MaintenanceOptions options;
    options.delta_c = pick(std::vector<double>{0.1, 0.3, 0.5});
    int mark = 0;
    for (int op = 0; op < 120; ++op) {
      const int64_t kind = rng.UniformInt(0, 10);
      INFO("seed " << seed << " op " << op << " kind " << kind);
      if (kind < 4) {
        RefSegment c;
        c.level = pick(levels);
        c.zeta = pick(zetas);
        c.r_hat = pick(r_hats);
        c.confidence = pick(confidences);
        c.source = pick(sources);
        c.mark = ++mark;
        const bool revalidates = rng.UniformInt(0, 2) == 1;
        Segment s = MakeSegment(c.level, c.zeta, c.r_hat, c.confidence, c.source, c.mark,
                                static_cast<int>(rng.UniformInt(1, 4)));
        CHECK(g.Offer(s, revalidates, options) == ref.Offer(c, revalidates, options.delta_c));
      } else if (kind < 6) {
        if (ref.segments.empty()) continue;
        RefSegment& m = ref.segments[static_cast<size_t>(
            rng.UniformInt(0, static_cast<int64_t>(ref.segments.size())))];
        ++m.accesses;
        m.last_access = ref.Clock(m);
        g.Touch(m.id);
      } else if (kind < 9) {
        const uint64_t level = static_cast<uint64_t>(rng.UniformInt(0, 3));
        ++ref.episodes;
        ++ref.level_episodes[level];
        g.CountEpisode(level);
      } else {
        options.prune_window = rng.UniformInt(0, 6);
        options.max_nodes = rng.UniformInt(0, 6);
        CHECK(g.Prune(options) == ref.Prune(options.prune_window, options.max_nodes));
      }
      CheckSame(g, ref);
    }
  }
}

}  // namespace
}  // namespace mira::memory
