// The online trigger per plan stage and per episode, the views it picks, and the simulated
// teacher's online plans from what the last view shows.
#include "mira/llm/online.h"

#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "mira/env/text.h"
#include "mira/llm/answer.h"
#include "mira/llm/prompts.h"
#include "mira/llm/teacher.h"
#include "mira/memory/segments.h"

namespace mira::llm {
namespace {

EpisodeSummary Failed(int stage, bool stage_zero) {
  EpisodeSummary e;
  e.last_stage = stage;
  e.stage_zero = stage_zero;
  e.episode_zero = false;
  return e;
}

TEST_CASE("the per-stage trigger fires after N stuck episodes in one stage", "[llm][online]") {
  TriggerOptions o;
  o.streak = 3;
  o.cooldown = 0;
  TriggerState st;
  // Stuck in stage 2 twice, once in stage 0 between: stage 2's streak goes on.
  CHECK_FALSE(TriggerOnEpisode(st, o, Failed(2, true), true));
  CHECK_FALSE(TriggerOnEpisode(st, o, Failed(0, true), true));
  CHECK_FALSE(TriggerOnEpisode(st, o, Failed(2, true), true));
  CHECK(st.stage_streaks.at(2) == 2);
  CHECK(TriggerOnEpisode(st, o, Failed(2, true), true));  // the third: ask about stage 2
  CHECK(st.stage_streaks.count(2) == 0);
  CHECK(st.stage_streaks.at(0) == 1);
  // Utility on the stuck stage's steps breaks its streak; a success clears every streak.
  CHECK_FALSE(TriggerOnEpisode(st, o, Failed(0, false), true));
  CHECK(st.stage_streaks.count(0) == 0);
  CHECK_FALSE(TriggerOnEpisode(st, o, Failed(4, true), true));
  EpisodeSummary win;
  win.success = true;
  win.last_stage = 4;
  CHECK_FALSE(TriggerOnEpisode(st, o, win, true));
  CHECK(st.stage_streaks.empty());
}

TEST_CASE("the trigger waits for the cooldown and for leave to ask", "[llm][online]") {
  TriggerOptions o;
  o.streak = 2;
  o.cooldown = 5;
  TriggerState st;
  st.since_query = 3;
  CHECK_FALSE(TriggerOnEpisode(st, o, Failed(1, true), true));   // streak 1
  CHECK_FALSE(TriggerOnEpisode(st, o, Failed(1, true), false));  // due, no budget: counts stay
  CHECK(st.stage_streaks.at(1) == 2);
  CHECK(st.since_query == 5);
  CHECK(TriggerOnEpisode(st, o, Failed(1, true), true));  // due, 6 episodes since the last
  CHECK(st.since_query == 0);
  CHECK_FALSE(TriggerOnEpisode(st, o, Failed(1, true), true));
  CHECK_FALSE(TriggerOnEpisode(st, o, Failed(1, true), true));  // due again, but in cooldown
}

TEST_CASE("the per-episode trigger counts episodes with zero utility everywhere", "[llm][online]") {
  TriggerOptions o;
  o.per_stage = false;
  o.streak = 2;
  o.cooldown = 0;
  TriggerState st;
  EpisodeSummary zero = Failed(0, true);
  zero.episode_zero = true;
  EpisodeSummary some = Failed(0, true);  // its stuck stage had none, another stage had some
  CHECK_FALSE(TriggerOnEpisode(st, o, zero, true));
  CHECK_FALSE(TriggerOnEpisode(st, o, some, true));
  CHECK(st.zero_streak == 0);
  CHECK_FALSE(TriggerOnEpisode(st, o, zero, true));
  CHECK(TriggerOnEpisode(st, o, zero, true));
  CHECK(st.zero_streak == 0);
}

env::SymbolicState At(int x, int y, int dir) {
  env::SymbolicState s;
  s.x = x;
  s.y = y;
  s.dir = dir;
  return s;
}

TEST_CASE("TargetInView is MiniGrid's 7x7 view cone", "[llm][online]") {
  const env::Pos target{5, 5};
  CHECK(TargetInView(At(5, 8, 3), target, true));         // 3 ahead, facing north
  CHECK(TargetInView(At(2, 5, 0), target, true));         // 3 ahead, facing east
  CHECK(TargetInView(At(2, 2, 0), target, true));         // 3 ahead and 3 to the right
  CHECK_FALSE(TargetInView(At(2, 1, 0), target, true));   // 4 to the right
  CHECK_FALSE(TargetInView(At(6, 5, 0), target, true));   // behind
  CHECK(TargetInView(At(5, 4, 0), target, true));         // beside: 1 to the right
  CHECK_FALSE(TargetInView(At(5, 5, 0), target, true));   // on it
  CHECK_FALSE(TargetInView(At(5, 12, 3), target, true));  // 7 ahead
  CHECK(TargetInView(At(0, 0, 0), target, false));        // FrozenLake sees everything
}

TEST_CASE("ViewsOfTarget picks the last views with the target in sight", "[llm][online]") {
  const env::Pos target{5, 5};
  const std::vector<env::SymbolicState> run = {At(2, 5, 0), At(2, 5, 2), At(3, 5, 0), At(3, 5, 2),
                                               At(3, 5, 1)};
  // Facing west the target is behind; facing south at (3, 5) it is 2 to the left (in view).
  CHECK(ViewsOfTarget(run, target, true, 2) == std::vector<int>{2, 4});
  CHECK(ViewsOfTarget(run, target, true, 8) == std::vector<int>{0, 2, 4});
  // Never in sight: the run's last views.
  CHECK(ViewsOfTarget(run, env::Pos{-1, -1}, true, 2) == std::vector<int>{3, 4});
}

// The online prompt for DoorKey level `level` with the agent placed at `s`.
std::string PromptAt(const env::EnvParams& p, uint64_t level, const env::SymbolicState& s) {
  const std::vector<env::SymbolicState> views = {s};
  const PromptTemplate t = BuiltinTemplate("doorkey", "online");
  return Render(t, {{"views", DescribeViews(p, level, views)}});
}

TEST_CASE("the simulated teacher plans a walk to the key it sees, and the plan reaches it",
          "[llm][online]") {
  env::EnvParams p;
  p.name = "doorkey";
  p.size = 8;
  p = env::ResolveParams(p);
  int planned = 0;
  for (uint64_t level = 0; level < 20; ++level) {
    const auto e = env::MakeEnv(p);
    e->Reset(level);
    const env::SymbolicState start = e->Symbolic();
    const env::Subgoal key = env::CurrentSubgoal(*e);
    if (key.stage != 0 || !TargetInView(start, key.target, true)) continue;
    const std::string prompt = PromptAt(p, level, start);
    SimulatedTeacher teacher(*MakeTeacherProfile("accurate_segmented"));
    std::string why;
    const auto answer = ParseOnlineAnswer(teacher.Answer(prompt, 0), "doorkey", &why);
    REQUIRE(answer);
    INFO("level " << level << "\n" << prompt);
    if (answer->kind != OnlineAnswer::Kind::kPlan) continue;
    ++planned;
    CHECK(answer->actions.back() == 3);  // ends with pickup
    // Grafted from the start, the plan gives stage 0 and stage 1 new nodes of the target frame.
    memory::Graph g;
    const int added = GraftPlan(*answer, p, level, start, 0.9, g, memory::Frame::kTarget);
    CHECK(added >= 1);
    // The walk ends with the key picked up: its first piece makes progress on stage 0.
    REQUIRE(!g.Segments().empty());
    CHECK(g.Segments().front().r_hat > 0.0);
    for (const memory::Segment& s : g.Segments()) {
      CHECK(s.frame == memory::Frame::kTarget);
      CHECK(s.source == memory::Source::kOnlineLlm);
      CHECK(s.r_hat >= 0.0);
    }
  }
  // The key is in the first view on some levels, and the teacher plans a walk there each time
  // the way is clear.
  CHECK(planned >= 3);
}

}  // namespace
}  // namespace mira::llm
