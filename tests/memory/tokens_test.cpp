// Subgoal token parsing (the rule-based parser goal alignment ρ reads) and Jaccard similarity.
#include "mira/memory/tokens.h"

#include <catch2/catch.hpp>
#include <set>
#include <string>
#include <vector>

#include "env/env_test_util.h"
#include "mira/core/rng.h"
#include "mira/env/frozenlake.h"
#include "mira/env/minigrid.h"
#include "mira/env/planner.h"
#include "mira/env/subgoal.h"

namespace mira::memory {
namespace {

using env::Entity;
using env::Phase;
using env::Subgoal;

// The set of the named tokens (each must be in the vocabulary).
TokenSet Set(const std::vector<std::string>& names) {
  TokenSet s = 0;
  for (const std::string& n : names) {
    const auto bit = TokenBit(n);
    REQUIRE(bit.has_value());
    s |= *bit;
  }
  return s;
}

std::string Names(TokenSet s) {
  std::string out;
  for (const std::string& n : TokenNames(s)) out += (out.empty() ? "" : " ") + n;
  return "{" + out + "}";
}

void CheckParse(const std::string& text, const std::vector<std::string>& expected) {
  INFO("text: \"" << text << "\" parsed as " << Names(ParseSubgoalTokens(text)));
  CHECK(ParseSubgoalTokens(text) == Set(expected));
}

TEST_CASE("the token vocabulary has one bit per token in the documented order",
          "[memory][tokens]") {
  const std::vector<std::string> expected = {
      "key",    "door",   "goal", "ball",     "box",    "lava", "hole",   "red",   "green", "blue",
      "purple", "yellow", "grey", "navigate", "pickup", "drop", "toggle", "reach", "avoid"};
  CHECK(TokenVocabulary() == expected);
  for (size_t i = 0; i < expected.size(); ++i) {
    CHECK(TokenBit(expected[i]) == std::optional<TokenSet>(TokenSet{1} << i));
  }
  CHECK_FALSE(TokenBit("none").has_value());
  CHECK_FALSE(TokenBit("Key").has_value());
  CHECK_FALSE(TokenBit("").has_value());
  CHECK(TokenNames(Set({"toggle", "red", "door"})) ==
        std::vector<std::string>{"door", "red", "toggle"});
  CHECK(TokenNames(0).empty());
}

TEST_CASE("pickup phrasings parse to the pickup phase", "[memory][tokens]") {
  CheckParse("pick up the key", {"key", "pickup"});
  CheckParse("Pick up the yellow key.", {"key", "yellow", "pickup"});
  CheckParse("pickup key", {"key", "pickup"});
  CheckParse("grab the key", {"key", "pickup"});
  CheckParse("take the blue key", {"key", "blue", "pickup"});
  CheckParse("collect the keys", {"key", "pickup"});
  CheckParse("get the key", {"key", "pickup"});
  CheckParse("get key", {"key", "pickup"});
  CheckParse("pick up the purple ball", {"ball", "purple", "pickup"});
}

TEST_CASE("get the coloured key is a pickup too", "[memory][tokens]") {
  // "get the key" -> pickup is a documented rule; naming the key's colour does not change the
  // verb (DoorKey subgoals name coloured keys).
  CheckParse("get the yellow key", {"key", "yellow", "pickup"});
}

TEST_CASE("drop phrasings parse to the drop phase", "[memory][tokens]") {
  CheckParse("drop the red ball", {"ball", "red", "drop"});
  CheckParse("put down the box", {"box", "drop"});
  CheckParse("release the green ball", {"ball", "green", "drop"});
}

TEST_CASE("toggle phrasings parse to the toggle phase", "[memory][tokens]") {
  CheckParse("open the door", {"door", "toggle"});
  CheckParse("Open the RED door!", {"door", "red", "toggle"});
  CheckParse("toggle the blue door", {"door", "blue", "toggle"});
  CheckParse("unlock the yellow door with the key", {"door", "yellow", "toggle"});
  CheckParse("the agent opens the door", {"door", "toggle"});
}

TEST_CASE("reach phrasings and goal synonyms parse to reach the goal", "[memory][tokens]") {
  CheckParse("reach the goal", {"goal", "reach"});
  CheckParse("get to the goal", {"goal", "reach"});
  CheckParse("arrive at the exit", {"goal", "reach"});
  CheckParse("finish on the target square", {"goal", "reach"});
  CheckParse("walk onto the target cell", {"goal", "reach"});
  CheckParse("go to the goal", {"goal", "reach"});
  CheckParse("move to the green goal square", {"goal", "green", "reach"});
  CheckParse("reach the red ball", {"ball", "red", "reach"});
  // "target" alone (without square / cell) is no synonym.
  CheckParse("reach the target", {"reach"});
}

TEST_CASE("avoid phrasings parse to the avoid phase", "[memory][tokens]") {
  CheckParse("avoid the lava", {"lava", "avoid"});
  CheckParse("stay away from the lava", {"lava", "avoid"});
  CheckParse("don't step into the water", {"hole", "avoid"});
  CheckParse("dont step on holes", {"hole", "avoid"});
  CheckParse("Avoid the hole", {"hole", "avoid"});
}

TEST_CASE("navigate phrasings parse to the navigate phase", "[memory][tokens]") {
  CheckParse("go to the key", {"key", "navigate"});
  CheckParse("move to the door", {"door", "navigate"});
  CheckParse("walk to the red door", {"door", "red", "navigate"});
  CheckParse("navigate to the box", {"box", "navigate"});
  CheckParse("approach the grey ball", {"ball", "grey", "navigate"});
  CheckParse("approach the gray ball", {"ball", "grey", "navigate"});
  CheckParse("face the purple box", {"box", "purple", "navigate"});
  CheckParse("head to the blue door", {"door", "blue", "navigate"});
}

TEST_CASE("a text naming no phase gets navigate for objects and reach for the goal",
          "[memory][tokens]") {
  CheckParse("the key", {"key", "navigate"});
  CheckParse("yellow key", {"key", "yellow", "navigate"});
  CheckParse("the green door", {"door", "green", "navigate"});
  CheckParse("the goal", {"goal", "reach"});
  CheckParse("exit", {"goal", "reach"});
  CheckParse("target square", {"goal", "reach"});
  CheckParse("", {"navigate"});
  CheckParse("something else entirely", {"navigate"});
}

TEST_CASE("the first entity word and the colour right before it are taken", "[memory][tokens]") {
  CheckParse("go to the door next to the red ball", {"door", "navigate"});
  CheckParse("pick up the key, then open the door", {"key", "pickup"});
  CheckParse("go to the key and pick it up", {"key", "navigate"});
  CheckParse("open the blue door behind the yellow key", {"door", "blue", "toggle"});
  // A colour not right before the entity is not the entity's.
  CheckParse("red: go to the door", {"door", "navigate"});
}

// Every entity and phase of env::Subgoal (and every colour): the text SubgoalText prints parses
// back to the set SubgoalTokenSet gives.
TEST_CASE("every subgoal text parses back to its own token set", "[memory][tokens]") {
  const Entity entities[] = {Entity::kNone, Entity::kKey, Entity::kDoor, Entity::kGoal,
                             Entity::kBall, Entity::kBox, Entity::kLava, Entity::kHole};
  const Phase phases[] = {Phase::kNavigate, Phase::kPickup, Phase::kDrop,
                          Phase::kToggle,   Phase::kReach,  Phase::kAvoid};
  for (Entity e : entities) {
    for (Phase p : phases) {
      for (int colour = -1; colour < env::kNumColours; ++colour) {
        if (e == Entity::kNone && colour >= 0) continue;  // a colour of nothing: not a subgoal
        Subgoal s;
        s.entity = e;
        s.phase = p;
        s.colour = colour;
        const std::string text = env::SubgoalText(s);
        INFO("\"" << text << "\": parsed " << Names(ParseSubgoalTokens(text)) << ", subgoal "
                  << Names(SubgoalTokenSet(s)));
        CHECK(ParseSubgoalTokens(text) == SubgoalTokenSet(s));
      }
    }
  }
}

TEST_CASE("SubgoalTokenSet holds the subgoal's entity, colour and phase", "[memory][tokens]") {
  Subgoal s;
  s.entity = Entity::kDoor;
  s.colour = env::kRed;
  s.phase = Phase::kToggle;
  CHECK(SubgoalTokenSet(s) == Set({"door", "red", "toggle"}));
  s.entity = Entity::kNone;
  s.colour = -1;
  s.phase = Phase::kDrop;
  CHECK(SubgoalTokenSet(s) == Set({"drop"}));  // "none" has no token
}

// The subgoals envs really produce: hand-built states of each task and the states the plans
// and random walks of generated levels pass through.
TEST_CASE("every subgoal the envs produce parses back from its text", "[memory][tokens]") {
  using env::testing::Loaded;
  using env::testing::Parse;
  std::vector<Subgoal> seen;
  const auto check = [&](const env::Env& e) { seen.push_back(env::CurrentSubgoal(e)); };

  // DoorKey: key, pickup, door, open, goal.
  {
    env::MiniGridEnv e = Loaded(Parse(env::Task::kDoorKey, {"WWWWWWWWWWWW",  //
                                                            "WW>>KYWW  WW",  //
                                                            "WW    LYGGWW",  //
                                                            "WWWWWWWWWWWW"}));
    check(e);
    for (int a : {env::kLeft, env::kRight, env::kPickup, env::kForward, env::kRight, env::kForward,
                  env::kLeft, env::kToggle}) {
      e.Step(a);
      check(e);
    }
  }
  // Distracted DoorKey: drop a ball, a box, a key of the wrong colour.
  for (const env::Cell carried :
       {env::Cell{env::kBall, env::kRed, 0, 0}, env::Cell{env::kBox, env::kPurple, 0, 0},
        env::Cell{env::kKey, env::kBlue, 0, 0}}) {
    env::MiniGridState st = Parse(env::Task::kDistractedDoorKey, {"WWWWWWWWWWWW",  //
                                                                  "WW>>KYWW  WW",  //
                                                                  "WW    LYGGWW",  //
                                                                  "WWWWWWWWWWWW"});
    st.carrying = carried;
    env::MiniGridEnv e = Loaded(st);
    REQUIRE(env::CurrentSubgoal(e).phase == Phase::kDrop);
    check(e);
  }
  // RedBlueDoors: red door, open it, blue door, open it.
  {
    env::MiniGridState st = Parse(env::Task::kRedBlueDoors, {"WWWWWWWWWW",  //
                                                             "WWDR>>DBWW",  //
                                                             "WWWWWWWWWW"});
    st.red_door_pos = {1, 1};
    st.blue_door_pos = {3, 1};
    env::MiniGridEnv e = Loaded(st);
    check(e);
    for (int a : {env::kLeft, env::kLeft, env::kToggle, env::kRight, env::kRight}) {
      e.Step(a);
      check(e);
    }
  }
  // LavaCrossing and GoToRedBall.
  check(Loaded(Parse(env::Task::kLavaCrossing, {"WWWWWWWWWW",  //
                                                "WW>>VRGGWW",  //
                                                "WWWWWWWWWW"})));
  {
    env::MiniGridState st = Parse(env::Task::kGoToRedBall, {"WWWWWWWWWW",  //
                                                            "WW>>  ARWW",  //
                                                            "WWWWWWWWWW"});
    st.goto_targets = {{3, 1}};
    check(Loaded(st));
  }
  // FrozenLake.
  {
    env::EnvParams p;
    p.name = "frozenlake";
    env::FrozenLakeEnv lake(p);
    lake.Reset(0);
    check(lake);
  }
  // Generated levels: along each plan and along random walks.
  core::Rng rng(7);
  for (const char* name :
       {"doorkey", "lavacrossing", "redbluedoors", "redball", "distracted_doorkey", "frozenlake"}) {
    env::EnvParams p;
    p.name = name;
    const auto e = env::MakeEnv(p);
    for (uint64_t level = 0; level < 5; ++level) {
      e->Reset(level);
      for (const env::PlannedStep& s : env::PlayPlan(*e, 500)) seen.push_back(s.subgoal);
      e->Reset(level);
      for (int t = 0; t < 200 && !e->Done(); ++t) {
        check(*e);
        e->Step(static_cast<int>(rng.UniformInt(0, e->NumActions())));
      }
    }
  }

  std::set<std::string> texts;
  for (const Subgoal& s : seen) {
    const std::string text = env::SubgoalText(s);
    texts.insert(text);
    INFO("\"" << text << "\": parsed " << Names(ParseSubgoalTokens(text)) << ", subgoal "
              << Names(SubgoalTokenSet(s)));
    CHECK(ParseSubgoalTokens(text) == SubgoalTokenSet(s));
  }
  // The hand-built states alone give these.
  for (const char* t :
       {"go to the key", "pick up the key", "go to the door", "open the door", "reach the goal",
        "drop the red ball", "drop the purple box", "drop the blue key", "go to the red door",
        "open the red door", "go to the blue door", "open the blue door", "reach the red ball"}) {
    INFO(t);
    CHECK(texts.count(t) == 1);
  }
}

TEST_CASE("Jaccard is the intersection over the union of two token sets", "[memory][tokens]") {
  const TokenSet door_toggle = Set({"door", "toggle"});
  const TokenSet red_door_toggle = Set({"door", "red", "toggle"});
  const TokenSet key_pickup = Set({"key", "pickup"});
  const TokenSet key_navigate = Set({"key", "navigate"});
  CHECK(Jaccard(door_toggle, door_toggle) == 1.0);
  CHECK(Jaccard(door_toggle, red_door_toggle) == Approx(2.0 / 3.0));
  CHECK(Jaccard(red_door_toggle, door_toggle) == Approx(2.0 / 3.0));
  CHECK(Jaccard(key_pickup, key_navigate) == Approx(1.0 / 3.0));
  CHECK(Jaccard(key_pickup, door_toggle) == 0.0);
  CHECK(Jaccard(Set({"door", "blue", "navigate"}), Set({"door", "red", "navigate"})) ==
        Approx(0.5));
  CHECK(Jaccard(0, 0) == 0.0);
  CHECK(Jaccard(0, key_pickup) == 0.0);
  CHECK(Jaccard(Set({"goal", "reach"}), Set({"goal"})) == Approx(0.5));
}

}  // namespace
}  // namespace mira::memory
