// The simulated teacher: it reads levels back out of their rendered description exactly, answers
// the offline prompt in a form the parsers take, and its profiles behave as described: the
// accurate teacher's segments replay with r_hat 1, the full one starts at the level start, the
// wasteful one scores lower, the unreliable one is corrupt (and, unsure, says so in its token
// probabilities). The same prompt and sample always give the same answer.
#include "mira/llm/teacher.h"

#include <fmt/format.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <set>
#include <string>
#include <vector>

#include "mira/env/frozenlake.h"
#include "mira/env/minigrid.h"
#include "mira/env/planner.h"
#include "mira/env/text.h"
#include "mira/llm/answer.h"
#include "mira/llm/client.h"
#include "mira/llm/offline.h"
#include "mira/llm/prompts.h"
#include "mira/memory/graph.h"
#include "mira/memory/graph_file.h"
#include "mira/memory/segments.h"

namespace mira::llm {
namespace {

env::EnvParams Params(const std::string& name, int size = 0) {
  env::EnvParams p;
  p.name = name;
  p.size = size;
  return env::ResolveParams(p);
}

// The offline prompt of `params`' level `level`, as BuildOfflinePrior renders it.
std::string OfflinePrompt(const env::EnvParams& params, uint64_t level) {
  const auto e = env::MakeEnv(params);
  e->Reset(level);
  return Render(BuiltinTemplate(params.name, "offline"), {{"level", env::DescribeLevel(*e)}});
}

std::string Describe(const env::Env& e) { return env::DescribeLevel(e); }

// Checks that `parsed` (from the level text) holds what `truth` (the env's state) does.
void CheckSameGrid(const env::MiniGridState& parsed, const env::MiniGridState& truth) {
  REQUIRE(parsed.width == truth.width);
  REQUIRE(parsed.height == truth.height);
  REQUIRE(parsed.cells.size() == truth.cells.size());
  for (int y = 0; y < truth.height; ++y) {
    for (int x = 0; x < truth.width; ++x) {
      const env::Cell& p = parsed.At(x, y);
      const env::Cell& t = truth.At(x, y);
      INFO("cell (" << x << ", " << y << "): parsed " << int(p.type) << "/" << int(p.colour) << "/"
                    << int(p.state) << ", env " << int(t.type) << "/" << int(t.colour) << "/"
                    << int(t.state));
      CHECK(p.SameEncoding(t));
    }
  }
  CHECK(parsed.agent_pos == truth.agent_pos);
  CHECK(parsed.agent_dir == truth.agent_dir);
  CHECK(parsed.carrying.SameEncoding(truth.carrying));
  CHECK(int(parsed.task) == int(truth.task));
  CHECK(parsed.mission == truth.mission);
  if (truth.task == env::Task::kRedBlueDoors) {
    CHECK(parsed.red_door_pos == truth.red_door_pos);
    CHECK(parsed.blue_door_pos == truth.blue_door_pos);
  }
  if (truth.task == env::Task::kGoToRedBall) {
    const auto sorted = [](std::vector<env::Pos> v) {
      v.erase(std::remove(v.begin(), v.end(), env::Pos{-1, -1}), v.end());
      std::sort(v.begin(), v.end(),
                [](env::Pos a, env::Pos b) { return a.y != b.y ? a.y < b.y : a.x < b.x; });
      return v;
    };
    CHECK(sorted(parsed.goto_targets) == sorted(truth.goto_targets));
  }
}

struct RoundTripCase {
  std::string name;
  int size;
};

TEST_CASE("ParseLevelDescription reads back every MiniGrid level it is shown", "[llm][teacher]") {
  const std::vector<RoundTripCase> cases = {
      {"doorkey", 5},      {"doorkey", 8},       {"doorkey", 16},     {"distracted_doorkey", 0},
      {"lavacrossing", 9}, {"lavacrossing", 11}, {"redbluedoors", 6}, {"redbluedoors", 8},
      {"redball", 0}};
  for (const RoundTripCase& c : cases) {
    const env::EnvParams params = Params(c.name, c.size);
    env::MiniGridEnv e(params);
    for (uint64_t level = 0; level < 40; ++level) {
      INFO(c.name << " size " << params.size << ", level " << level);
      e.Reset(level);
      // Levels with several red balls have their own test below.
      if (e.Mission() == "go to a red ball") continue;
      // Inside the whole offline prompt, as the teacher gets it.
      const std::string prompt =
          Render(BuiltinTemplate(c.name, "offline"), {{"level", Describe(e)}});
      std::string why;
      const std::optional<ParsedLevel> parsed = ParseLevelDescription(prompt, &why);
      INFO(why << "\n" << Describe(e));
      REQUIRE(parsed);
      CHECK_FALSE(parsed->frozenlake);
      CheckSameGrid(parsed->grid, e.ExportState());
    }
  }
}

TEST_CASE("ParseLevelDescription reads back GoToRedBall levels with several red balls",
          "[llm][teacher]") {
  // Red distractors next to the red ball make BabyAI say "go to a red ball"; every red ball is a
  // target then.
  const env::EnvParams params = Params("redball");
  env::MiniGridEnv e(params);
  int several = 0;
  for (uint64_t level = 0; level < 200 && several < 5; ++level) {
    e.Reset(level);
    if (e.Mission() != "go to a red ball") continue;
    ++several;
    INFO("level " << level << "\n" << Describe(e));
    std::string why;
    const auto parsed = ParseLevelDescription(Describe(e), &why);
    INFO(why);
    REQUIRE(parsed);
    CheckSameGrid(parsed->grid, e.ExportState());
  }
  CHECK(several == 5);
}

TEST_CASE("ParseLevelDescription reads the carried object mid-episode", "[llm][teacher]") {
  for (const char* name : {"doorkey", "distracted_doorkey"}) {
    const env::EnvParams params = Params(name, 8);
    env::MiniGridEnv e(params);
    for (uint64_t level = 0; level < 10; ++level) {
      INFO(name << " level " << level);
      e.Reset(level);
      const std::vector<env::PlannedStep> plan = env::PlayPlan(e, 1000);
      const auto pickup = std::find_if(plan.begin(), plan.end(), [](const env::PlannedStep& s) {
        return s.action == env::kPickup;
      });
      REQUIRE(pickup != plan.end());
      for (auto it = plan.begin(); it != pickup + 1; ++it) e.Step(it->action);
      REQUIRE(e.Carrying().type != env::kEmpty);
      std::string why;
      const auto parsed = ParseLevelDescription(Describe(e), &why);
      INFO(why << "\n" << Describe(e));
      REQUIRE(parsed);
      CheckSameGrid(parsed->grid, e.ExportState());
    }
  }
}

TEST_CASE("ParseLevelDescription reads back FrozenLake maps and the agent's state",
          "[llm][teacher]") {
  for (int side : {4, 8}) {
    env::EnvParams p = Params("frozenlake", side);
    p.slippery = false;
    env::FrozenLakeEnv e(p);
    for (uint64_t level = 0; level < 5; ++level) {
      e.Reset(level);
      // From the start and from a few steps in.
      for (int step = 0; step < 3 && !e.Done(); ++step) {
        INFO("side " << side << ", level " << level << ", step " << step);
        std::string why;
        const auto parsed = ParseLevelDescription(
            Render(BuiltinTemplate("frozenlake", "offline"), {{"level", Describe(e)}}), &why);
        INFO(why);
        REQUIRE(parsed);
        CHECK(parsed->frozenlake);
        const auto map = env::FrozenLakeMap(side);
        REQUIRE(parsed->lake_map.size() == map.size());
        for (size_t r = 0; r < map.size(); ++r) CHECK(parsed->lake_map[r] == map[r]);
        CHECK(parsed->lake_state == e.State());
        e.Step(step % 2 == 0 ? env::kLakeRight : env::kLakeDown);
      }
    }
  }
}

TEST_CASE("ParseLevelDescription refuses text that describes no level", "[llm][teacher]") {
  for (const std::string& text :
       {std::string(), std::string("Hello, please solve the level."),
        std::string("The grid has 2 columns and 2 rows"),
        std::string("The grid has 99 columns and 5 rows"),
        std::string("The grid has 5 columns and 5 rows.\nThe agent is at (9, 9), facing east.\n"
                    "Mission: use the key to open the door and then get to the goal.\n"),
        std::string("The grid has 5 columns and 5 rows.\nObjects: a purple unicorn at (2, 2).\n"),
        std::string("FrozenLake, 4 x 4: nothing else")}) {
    INFO(text);
    std::string why;
    std::optional<ParsedLevel> parsed;
    REQUIRE_NOTHROW(parsed = ParseLevelDescription(text, &why));
    CHECK_FALSE(parsed);
    CHECK_FALSE(why.empty());
  }
}

// The teacher's answer for a level, parsed and turned into a prepared prior graph.
struct TeacherPrior {
  std::string text;
  OfflineAnswer answer;
  memory::Graph graph;
  OfflineReport report;
};

TeacherPrior AskTeacher(const TeacherProfile& profile, const env::EnvParams& params,
                        uint64_t level) {
  TeacherPrior t;
  t.text = SimulatedTeacher(profile).Answer(OfflinePrompt(params, level), 0);
  std::string why;
  const auto answer = ParseOfflineAnswer(t.text, params.name, &why);
  INFO(t.text << "\n" << why);
  REQUIRE(answer);
  t.answer = *answer;
  AddAnswerToGraph(t.answer, params, level, 1.0, t.graph, t.report);
  REQUIRE_NOTHROW(memory::PrepareGraph(t.graph, params, "teacher answer"));
  return t;
}

TeacherProfile Profile(const std::string& name) {
  const auto p = MakeTeacherProfile(name);
  REQUIRE(p);
  return *p;
}

// The r_hat of each segment of `g`.
std::vector<double> RHats(const memory::Graph& g) {
  std::vector<double> r;
  for (const memory::Segment& s : g.Segments()) r.push_back(s.r_hat);
  return r;
}

double Sum(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return s;
}

TEST_CASE("MakeTeacherProfile knows the four profiles and their defaults", "[llm][teacher]") {
  CHECK(TeacherProfileNames() == "accurate_segmented, full, wasteful, unreliable");
  const TeacherProfile accurate = Profile("accurate_segmented");
  CHECK(accurate.segmented);
  CHECK_FALSE(accurate.wasteful);
  CHECK(accurate.wrong_action_rate == 0.0);
  CHECK(accurate.hallucination_rate == 0.0);
  CHECK_FALSE(Profile("full").segmented);
  CHECK(Profile("wasteful").wasteful);
  const TeacherProfile unreliable = Profile("unreliable");
  CHECK(unreliable.wrong_action_rate == 0.2);
  CHECK(unreliable.hallucination_rate == 0.3);
  CHECK_FALSE(MakeTeacherProfile("omniscient").has_value());
  CHECK_FALSE(MakeTeacherProfile("").has_value());
}

TEST_CASE("the accurate segmented teacher's segments replay on the level with r_hat 1",
          "[llm][teacher]") {
  for (const auto& [name, size] : std::vector<std::pair<std::string, int>>{
           {"doorkey", 5}, {"doorkey", 8}, {"distracted_doorkey", 8}}) {
    const env::EnvParams params = Params(name, size);
    for (uint64_t level = 0; level < 12; ++level) {
      INFO(name << " " << size << ", level " << level);
      const TeacherPrior t = AskTeacher(Profile("accurate_segmented"), params, level);
      INFO(t.text);
      // "From key pickup through the door, and from the door to the goal": two segments, the
      // first starting with the key in hand.
      REQUIRE(t.answer.segments.size() == 2);
      CHECK(t.answer.segments[0].start.carrying_type == env::kKey);
      CHECK(t.report.segments == 2);
      CHECK(t.report.segments_dropped == 0);
      CHECK(t.report.steps_cut == 0);
      REQUIRE_FALSE(t.graph.Segments().empty());
      for (const memory::Segment& s : t.graph.Segments()) {
        INFO("segment " << s.id << " for " << s.zeta);
        CHECK(s.r_hat == Approx(1.0));
        CHECK(s.level == level);
        CHECK(s.source == memory::Source::kOfflineLlm);
        CHECK_NOTHROW(memory::ReplaySegment(s, params, "replay"));
      }
      // The last one serves the final goal: the episode ends with success along it.
      bool serves_final = false;
      for (const memory::Segment& s : t.graph.Segments()) {
        serves_final |= t.graph.IsFinalGoal(s.zeta);
      }
      CHECK(serves_final);
    }
  }
}

TEST_CASE("the accurate teacher answers every env's offline prompt with segments that fit",
          "[llm][teacher]") {
  for (const auto& [name, size] : std::vector<std::pair<std::string, int>>{{"lavacrossing", 9},
                                                                           {"lavacrossing", 11},
                                                                           {"redbluedoors", 6},
                                                                           {"redbluedoors", 8},
                                                                           {"redball", 0},
                                                                           {"frozenlake", 4},
                                                                           {"frozenlake", 8}}) {
    const env::EnvParams params = Params(name, size);
    const auto e = env::MakeEnv(params);
    for (uint64_t level = 0; level < 8; ++level) {
      INFO(name << " " << size << ", level " << level);
      e->Reset(level);
      if (e->Mission() == "go to a red ball") continue;  // tested below
      const TeacherPrior t = AskTeacher(Profile("accurate_segmented"), params, level);
      INFO(t.text);
      CHECK(t.report.segments == static_cast<int>(t.answer.segments.size()));
      CHECK(t.report.segments_dropped == 0);
      CHECK(t.report.steps_cut == 0);
      REQUIRE_FALSE(t.graph.Segments().empty());
      // The shortest plan scores 1 (FrozenLake's second-best path may not).
      const std::vector<double> r = RHats(t.graph);
      CHECK(*std::max_element(r.begin(), r.end()) == Approx(1.0));
      for (const memory::Segment& s : t.graph.Segments()) {
        CHECK_NOTHROW(memory::ReplaySegment(s, params, "replay"));
      }
    }
  }
}

TEST_CASE("the accurate teacher solves GoToRedBall levels with several red balls",
          "[llm][teacher]") {
  const env::EnvParams params = Params("redball");
  const auto e = env::MakeEnv(params);
  int several = 0;
  for (uint64_t level = 0; level < 200 && several < 5; ++level) {
    e->Reset(level);
    if (e->Mission() != "go to a red ball") continue;
    ++several;
    INFO("level " << level);
    const TeacherPrior t = AskTeacher(Profile("accurate_segmented"), params, level);
    INFO(t.text);
    CHECK(t.report.segments_dropped == 0);
    CHECK(t.report.steps_cut == 0);
    REQUIRE_FALSE(t.graph.Segments().empty());
    for (double r : RHats(t.graph)) CHECK(r == Approx(1.0));
  }
  CHECK(several == 5);
}

TEST_CASE("the full teacher gives one segment from the level start", "[llm][teacher]") {
  for (int size : {5, 8}) {
    const env::EnvParams params = Params("doorkey", size);
    for (uint64_t level = 0; level < 12; ++level) {
      INFO("size " << size << ", level " << level);
      const TeacherPrior t = AskTeacher(Profile("full"), params, level);
      REQUIRE(t.answer.segments.size() == 1);
      const auto e = env::MakeEnv(params);
      e->Reset(level);
      const env::SymbolicState start = e->Symbolic();
      const AnswerSegment& s = t.answer.segments[0];
      CHECK(s.start.x == start.x);
      CHECK(s.start.y == start.y);
      CHECK(s.start.dir == start.dir);
      CHECK(s.start.carrying_type == 0);
      CHECK(t.report.segments == 1);
      CHECK(t.report.steps_cut == 0);
      // Its actions solve the level from the start.
      double reward = 0.0;
      for (int a : s.actions) {
        REQUIRE_FALSE(e->Done());
        reward += e->Step(a).reward;
      }
      CHECK(e->Done());
      CHECK(reward > 0.0);
      for (double r : RHats(t.graph)) CHECK(r == Approx(1.0));
    }
  }
}

TEST_CASE("the wasteful teacher's segments score a lower r_hat than the full teacher's",
          "[llm][teacher]") {
  const env::EnvParams params = Params("doorkey", 8);
  for (uint64_t level = 0; level < 10; ++level) {
    INFO("level " << level);
    const TeacherPrior full = AskTeacher(Profile("full"), params, level);
    const TeacherPrior wasteful = AskTeacher(Profile("wasteful"), params, level);
    REQUIRE(wasteful.answer.segments.size() == 1);
    // Four extra turns after the pickup.
    CHECK(wasteful.answer.segments[0].actions.size() == full.answer.segments[0].actions.size() + 4);
    const std::vector<double> r = RHats(wasteful.graph);
    REQUIRE_FALSE(r.empty());
    CHECK(*std::min_element(r.begin(), r.end()) < 1.0);
    CHECK(Sum(r) < Sum(RHats(full.graph)));
    CHECK(wasteful.report.steps_cut == 0);  // wasted, not impossible
  }
}

TEST_CASE("the unreliable teacher's segments are corrupt and score lower", "[llm][teacher]") {
  const env::EnvParams params = Params("doorkey", 8);
  int differing = 0, damaged = 0;
  double accurate_r = 0.0, unreliable_r = 0.0;
  for (uint64_t level = 0; level < 20; ++level) {
    INFO("level " << level);
    const TeacherPrior accurate = AskTeacher(Profile("accurate_segmented"), params, level);
    std::string why;
    TeacherPrior u;
    u.text = SimulatedTeacher(Profile("unreliable")).Answer(OfflinePrompt(params, level), 0);
    const auto answer = ParseOfflineAnswer(u.text, "doorkey", &why);
    INFO(u.text << "\n" << why);
    REQUIRE(answer);  // corrupt, yet well-formed
    AddAnswerToGraph(*answer, params, level, 1.0, u.graph, u.report);
    REQUIRE_NOTHROW(memory::PrepareGraph(u.graph, params, "unreliable answer"));
    if (u.text != accurate.text) ++differing;
    if (u.report.segments_dropped > 0 || u.report.steps_cut > 0) ++damaged;
    accurate_r += Sum(RHats(accurate.graph));
    unreliable_r += Sum(RHats(u.graph));
  }
  CHECK(differing >= 15);
  CHECK(damaged >= 5);
  CHECK(unreliable_r < accurate_r);
}

// The accurate teacher's answer and one of `profile` for the same prompt, parsed.
std::pair<OfflineAnswer, OfflineAnswer> AnswerPair(const TeacherProfile& profile,
                                                   const std::string& prompt) {
  std::string why;
  const auto truth = ParseOfflineAnswer(
      SimulatedTeacher(Profile("accurate_segmented")).Answer(prompt, 0), "doorkey", &why);
  const auto other =
      ParseOfflineAnswer(SimulatedTeacher(profile).Answer(prompt, 0), "doorkey", &why);
  INFO(why);
  REQUIRE(truth);
  REQUIRE(other);
  REQUIRE(other->segments.size() == truth->segments.size());
  return {*truth, *other};
}

TEST_CASE("a wrong action rate of 1 replaces every action by another", "[llm][teacher]") {
  const env::EnvParams params = Params("doorkey", 8);
  TeacherProfile wrong = Profile("accurate_segmented");
  wrong.name = "all_wrong";
  wrong.wrong_action_rate = 1.0;
  for (uint64_t level = 0; level < 20; ++level) {
    INFO("level " << level);
    const auto [truth, w] = AnswerPair(wrong, OfflinePrompt(params, level));
    for (size_t s = 0; s < truth.segments.size(); ++s) {
      const AnswerSegment& t = truth.segments[s];
      REQUIRE(w.segments[s].actions.size() == t.actions.size());
      for (size_t k = 0; k < t.actions.size(); ++k) {
        INFO("segment " << s << ", action " << k);
        CHECK(w.segments[s].actions[k] != t.actions[k]);
      }
      CHECK(w.segments[s].start == t.start);  // starts untouched
    }
  }
}

TEST_CASE("a hallucination rate of 1 moves every segment start to another cell", "[llm][teacher]") {
  // "per segment: its start moved to a wrong cell" (teacher.h).
  const env::EnvParams params = Params("doorkey", 8);
  TeacherProfile moved = Profile("accurate_segmented");
  moved.name = "all_moved";
  moved.hallucination_rate = 1.0;
  for (uint64_t level = 0; level < 20; ++level) {
    INFO("level " << level);
    const auto [truth, m] = AnswerPair(moved, OfflinePrompt(params, level));
    for (size_t s = 0; s < truth.segments.size(); ++s) {
      const AnswerSegment& t = truth.segments[s];
      INFO("segment " << s << " starts at (" << t.start.x << ", " << t.start.y << ")");
      CHECK((m.segments[s].start.x != t.start.x || m.segments[s].start.y != t.start.y));
      CHECK(m.segments[s].actions == t.actions);  // actions untouched
    }
  }
}

TEST_CASE("an unsure unreliable teacher shows it in its token confidence", "[llm][teacher]") {
  const env::EnvParams params = Params("doorkey", 8);
  TeacherProfile unsure = Profile("unreliable");
  unsure.confident = false;
  TeacherProfile sure = Profile("unreliable");
  sure.confident = true;
  int lower = 0, corrupted = 0;
  for (uint64_t level = 0; level < 20; ++level) {
    INFO("level " << level);
    ChatRequest request;
    request.messages.push_back({"user", OfflinePrompt(params, level)});
    request.logprobs = true;
    ProviderError error;
    const auto accurate = SimulatedTeacher(Profile("accurate_segmented")).Complete(request, &error);
    SimulatedTeacher unsure_teacher(unsure), sure_teacher(sure);
    const auto u = unsure_teacher.Complete(request, &error);
    const auto c = sure_teacher.Complete(request, &error);
    REQUIRE(accurate);
    REQUIRE(u);
    REQUIRE(c);
    REQUIRE(accurate->choices.size() == 1);
    REQUIRE(u->choices.size() == 1);
    const Choice& a = accurate->choices[0];
    const Choice& uc = u->choices[0];
    // Tokens and log-probabilities come in pairs and spell the text.
    for (const Choice* ch : {&a, &uc, &c->choices[0]}) {
      REQUIRE(ch->tokens.size() == ch->logprobs.size());
      std::string joined;
      for (const std::string& t : ch->tokens) joined += t;
      CHECK(joined == ch->text);
      for (double lp : ch->logprobs) CHECK(lp <= 0.0);
    }
    const auto conf_a = TokenConfidence(a);
    const auto conf_u = TokenConfidence(uc);
    const auto conf_c = TokenConfidence(c->choices[0]);
    REQUIRE(conf_a);
    REQUIRE(conf_u);
    REQUIRE(conf_c);
    CHECK(*conf_a >= 0.65);  // the accurate teacher passes screening at the default tau
    // The same errors with and without doubt: the same text.
    CHECK(uc.text == c->choices[0].text);
    if (uc.text != a.text) {
      ++corrupted;
      CHECK(*conf_u < *conf_a);
      CHECK(*conf_c > *conf_u);  // a confident liar looks sure
      if (*conf_u < *conf_a) ++lower;
    }
  }
  CHECK(corrupted >= 15);
  CHECK(lower == corrupted);
}

TEST_CASE("an unsure teacher's wrong plans all fail the value unit and some pass whole",
          "[llm][teacher][screening]") {
  const env::EnvParams params = Params("doorkey", 8);
  TeacherProfile unsure = Profile("unreliable");
  unsure.confident = false;
  int wrong = 0, passed_whole = 0;
  for (uint64_t level = 0; level < 200; ++level) {
    const auto e = env::MakeEnv(params);
    e->Reset(level);
    const std::string prompt = Render(BuiltinTemplate(params.name, "plan"),
                                      {{"level", env::DescribeLevel(*e)}, {"feedback", ""}});
    ChatRequest request;
    request.messages.push_back({"user", prompt});
    request.logprobs = true;
    ProviderError error;
    const auto right = SimulatedTeacher(Profile("accurate_segmented")).Complete(request, &error);
    const auto r = SimulatedTeacher(unsure).Complete(request, &error);
    REQUIRE(right);
    REQUIRE(r);
    const Choice& c = r->choices.at(0);
    INFO("level " << level << ": " << c.text);
    std::string why;
    const auto plan = ParsePlanAnswer(c.text, &why);
    const auto want = ParsePlanAnswer(right->choices.at(0).text, &why);
    REQUIRE(plan);
    REQUIRE(want);
    if (plan->size() < want->size() &&
        std::equal(plan->begin(), plan->end(), want->begin(),
                   [](const skills::Skill& a, const skills::Skill& b) {
                     return skills::SkillText(a) == skills::SkillText(b);
                   })) {
      continue;  // a plan that stops short has no step left to be unsure of
    }
    const auto value = WeakestValueConfidence(c);
    const auto whole = TokenConfidence(c);
    REQUIRE(value);
    REQUIRE(whole);
    if (c.text == right->choices.at(0).text) {
      CHECK(*value >= 0.65);  // a right plan passes either way
      continue;
    }
    ++wrong;
    CHECK(*value < 0.65);  // its unsure step fails it
    if (*whole >= 0.65) ++passed_whole;
  }
  // The unreliable teacher gets about one plan in eight wrong (26 of these 200); a plan of
  // several steps with one unsure step keeps the whole completion's mean above tau (7 of them).
  CHECK(wrong >= 15);
  CHECK(passed_whole >= 3);
}

TEST_CASE("Complete honours logprobs false and n, and names its identity", "[llm][teacher]") {
  const env::EnvParams params = Params("doorkey", 5);
  SimulatedTeacher teacher(Profile("unreliable"));
  ChatRequest request;
  request.messages.push_back({"system", "ignored"});
  request.messages.push_back({"user", OfflinePrompt(params, 3)});
  request.logprobs = false;
  request.n = 3;
  ProviderError error;
  const auto r = teacher.Complete(request, &error);
  REQUIRE(r);
  REQUIRE(r->choices.size() == 3);
  for (const Choice& c : r->choices) {
    CHECK(c.tokens.empty());
    CHECK(c.logprobs.empty());
    CHECK(c.finish_reason == "stop");
    CHECK_FALSE(TokenConfidence(c).has_value());
  }
  CHECK(r->completion_tokens > 0);
  CHECK(r->prompt_tokens > 0);
  CHECK(r->served_model == teacher.Identity(request));
  CHECK_THAT(teacher.Identity(request), Catch::StartsWith("simulated:unreliable"));
  CHECK(teacher.Name() == "simulated");
  // Profiles and seeds are told apart by identity (they are cache keys).
  TeacherProfile other = Profile("unreliable");
  other.seed = 7;
  CHECK(SimulatedTeacher(other).Identity(request) != teacher.Identity(request));
  TeacherProfile unsure = Profile("unreliable");
  unsure.confident = false;
  CHECK(SimulatedTeacher(unsure).Identity(request) != teacher.Identity(request));
  CHECK(SimulatedTeacher(Profile("full")).Identity(request) !=
        SimulatedTeacher(Profile("wasteful")).Identity(request));
}

TEST_CASE("the teacher is deterministic, and only the unreliable one varies with the sample",
          "[llm][teacher]") {
  const env::EnvParams params = Params("doorkey", 8);
  for (const char* name : {"accurate_segmented", "full", "wasteful", "unreliable"}) {
    INFO(name);
    const TeacherProfile p = Profile(name);
    std::set<std::string> distinct;
    for (uint64_t level = 0; level < 4; ++level) {
      const std::string prompt = OfflinePrompt(params, level);
      const std::string first = SimulatedTeacher(p).Answer(prompt, 0);
      CHECK(SimulatedTeacher(p).Answer(prompt, 0) == first);  // a fresh teacher agrees
      for (int sample = 1; sample < 6; ++sample) {
        const std::string again = SimulatedTeacher(p).Answer(prompt, sample);
        CHECK(again == SimulatedTeacher(p).Answer(prompt, sample));
        if (p.wrong_action_rate == 0.0 && p.hallucination_rate == 0.0) CHECK(again == first);
        if (again != first) distinct.insert(std::to_string(level) + ":" + again);
      }
    }
    if (std::string(name) == "unreliable") CHECK_FALSE(distinct.empty());
  }
}

TEST_CASE("the teacher answers a prompt it cannot read with prose that fails parsing",
          "[llm][teacher]") {
  SimulatedTeacher teacher(Profile("accurate_segmented"));
  const std::string text = teacher.Answer("Solve this level please. The grid is big.", 0);
  CHECK_FALSE(text.empty());
  std::string why;
  CHECK_FALSE(ParseOfflineAnswer(text, "doorkey", &why).has_value());
  ChatRequest request;
  request.messages.push_back({"user", "nonsense"});
  ProviderError error;
  const auto r = teacher.Complete(request, &error);
  REQUIRE(r);
  const auto conf = TokenConfidence(r->choices.at(0));
  REQUIRE(conf);
  CHECK(*conf < 0.65);
}

TEST_CASE("the teacher's online answers to the online prompt parse", "[llm][teacher]") {
  for (const char* name : {"doorkey", "lavacrossing", "redball", "frozenlake"}) {
    const env::EnvParams params = Params(name);
    const auto e = env::MakeEnv(params);
    for (uint64_t level = 0; level < 5; ++level) {
      INFO(name << " level " << level);
      e->Reset(level);
      const std::string prompt =
          Render(BuiltinTemplate(name, "online"), {{"views", env::DescribeView(*e)}});
      const std::string text = SimulatedTeacher(Profile("accurate_segmented")).Answer(prompt, 0);
      std::string why;
      const auto answer = ParseOnlineAnswer(text, name, &why);
      INFO(prompt << "\n" << text << "\n" << why);
      CHECK(answer.has_value());
    }
  }
}

TEST_CASE("an unreliable teacher's online answers are sometimes misaligned, and unsure then",
          "[llm][teacher]") {
  // The paper's late switch (Q5): the degraded model discourages the useful action (or plans a
  // step into a hole). Accurate profiles never do; an unconfident teacher says it with low
  // token probabilities, so screening can catch it.
  TeacherProfile unreliable = Profile("unreliable");
  unreliable.confident = false;
  for (const char* name : {"doorkey", "frozenlake"}) {
    const env::EnvParams params = Params(name);
    const auto e = env::MakeEnv(params);
    int wrong = 0, asked = 0;
    for (uint64_t level = 0; level < 12; ++level) {
      e->Reset(level);
      for (int step = 0; step < 3; ++step) {
        const std::string prompt =
            Render(BuiltinTemplate(name, "online"), {{"views", env::DescribeView(*e)}});
        const std::string right = SimulatedTeacher(Profile("full")).Answer(prompt, 0);
        for (int sample = 0; sample < 4; ++sample) {
          INFO(name << " level " << level << " sample " << sample << "\n" << prompt);
          CHECK(SimulatedTeacher(Profile("accurate_segmented")).Answer(prompt, sample) == right);
          CHECK(SimulatedTeacher(Profile("full")).Answer(prompt, sample) == right);
          const std::string text = SimulatedTeacher(unreliable).Answer(prompt, sample);
          std::string why;
          const auto answer = ParseOnlineAnswer(text, name, &why);
          const auto want = ParseOnlineAnswer(right, name, &why);
          REQUIRE(answer);
          REQUIRE(want);
          ++asked;
          ChatRequest request;
          request.messages.push_back({"user", prompt});
          request.seed = static_cast<uint64_t>(sample);
          ProviderError error;
          const auto r = SimulatedTeacher(unreliable).Complete(request, &error);
          REQUIRE(r);
          const auto conf = TokenConfidence(r->choices.at(0));
          REQUIRE(conf);
          if (text == right) {
            CHECK(*conf > 0.9);
            continue;
          }
          ++wrong;
          INFO(right << " -> " << text);
          CHECK(*conf < 0.65);
          if (answer->kind == want->kind) {
            // Nothing in view: it discourages moving on instead of the object actions.
            CHECK(answer->kind == OnlineAnswer::Kind::kDiscourage);
            CHECK(answer->actions == std::vector<int>{env::kForward});
            continue;
          }
          // Misaligned: the action the right plan ends with (on its object: pickup, toggle, the
          // step onto the goal) is discouraged, or a discouraged move is planned.
          const auto& planned =
              answer->kind == OnlineAnswer::Kind::kPlan ? answer->actions : want->actions;
          const auto& discouraged =
              answer->kind == OnlineAnswer::Kind::kPlan ? want->actions : answer->actions;
          if (std::string(name) == "frozenlake" || want->kind == OnlineAnswer::Kind::kPlan) {
            const int useful = std::string(name) == "frozenlake" ? planned.front() : planned.back();
            CHECK(std::find(discouraged.begin(), discouraged.end(), useful) != discouraged.end());
          }
        }
        e->Step(2);  // forward (MiniGrid), right (FrozenLake)
      }
    }
    INFO(name << ": " << wrong << " of " << asked << " wrong");
    CHECK(wrong > 0);
    CHECK(wrong < asked / 2);  // at the profile's rate of 0.2
  }
}

}  // namespace
}  // namespace mira::llm
