// Graph files: the JSON document round-trips, and bad files are refused with messages that
// name the file and the node; PrepareGraph refuses segments that do not fit their level.
#include "mira/memory/graph_file.h"

#include <fmt/format.h>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "mira/core/check.h"
#include "mira/core/error.h"
#include "mira/env/env.h"
#include "mira/env/minigrid.h"
#include "mira/env/subgoal.h"
#include "mira/memory/segments.h"
#include "support/process.h"

namespace mira::memory {
namespace {

using nlohmann::json;

env::SymbolicState State(int x, int y, int dir) {
  env::SymbolicState s;
  s.x = x;
  s.y = y;
  s.dir = dir;
  return s;
}

// A graph using every field the format has.
Graph FullGraph() {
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
  k0.text = "open the red door";
  k0.tokens = ParseSubgoalTokens(k0.text);
  g.AddGoal(k0);
  GoalNode k1;
  k1.id = "k1";
  k1.text = "something the parser reads differently";
  k1.tokens = *TokenBit("key") | *TokenBit("pickup");  // tokens given, not parsed
  g.AddGoal(k1);
  GoalNode empty;
  empty.id = "k2";
  empty.text = "";
  empty.tokens = 0;
  g.AddGoal(empty);

  Segment a;
  a.id = 3;
  a.zeta = "k0";
  a.level = 7;
  a.source = Source::kOfflineLlm;
  a.confidence = 0.9;
  a.r_hat = 1.0 / 3.0;
  a.accesses = 2;
  a.last_access = 5;
  a.created = 1;
  env::SymbolicState start = State(1, 2, 3);
  start.carrying_type = env::kKey;
  start.carrying_colour = env::kYellow;
  start.num_doors = 1;
  start.door_states[0] = env::kLocked;
  for (int k = 0; k < 3; ++k) {
    Step st;
    st.state = start;
    st.state.x = 1 + k;
    st.action = k == 2 ? env::kToggle : env::kForward;
    a.steps.push_back(st);
  }
  g.Insert(a);

  Segment b;
  b.id = 5;
  b.zeta = "g0";
  b.level.reset();
  b.source = Source::kOnlineLlm;
  b.confidence = 0.1 + 0.2;  // 0.30000000000000004: needs every digit
  b.r_hat = 0.7;
  env::SymbolicState level_doors = State(4, 4, 0);
  level_doors.num_doors = kLevelDoors;
  b.steps.push_back({level_doors, env::kLeft});
  g.Insert(b);

  Segment c;
  c.id = 9;
  c.zeta = "k1";
  c.level = 0;
  c.source = Source::kAgent;
  c.confidence = 1.0;
  c.r_hat = 0.0;
  c.accesses = 0;
  c.last_access = -1;
  c.created = 0;
  env::SymbolicState two_doors = State(2, 1, 1);
  two_doors.carrying_type = env::kBall;
  two_doors.carrying_colour = env::kGrey;
  two_doors.num_doors = 2;
  two_doors.door_states = {env::kOpen, env::kClosed, 0, 0};
  for (int action : {env::kRight, env::kPickup, env::kDrop, env::kDone}) {
    c.steps.push_back({two_doors, action});
  }
  g.Insert(c);

  g.SetClocks(42, {{7, 5}, {0, 9}}, {{0, 42}, {1, 30}, {3, 8}});
  g.SetNextId(12);
  return g;
}

void CheckSameGraph(const Graph& a, const Graph& b) {
  REQUIRE(a.Goals().size() == b.Goals().size());
  for (size_t i = 0; i < a.Goals().size(); ++i) {
    INFO("goal " << a.Goals()[i].id);
    CHECK(a.Goals()[i].id == b.Goals()[i].id);
    CHECK(a.Goals()[i].text == b.Goals()[i].text);
    CHECK(a.Goals()[i].tokens == b.Goals()[i].tokens);
    CHECK(a.Goals()[i].final_goal == b.Goals()[i].final_goal);
    CHECK(a.Goals()[i].subgoals == b.Goals()[i].subgoals);
  }
  REQUIRE(a.Segments().size() == b.Segments().size());
  for (size_t i = 0; i < a.Segments().size(); ++i) {
    const Segment& x = a.Segments()[i];
    const Segment& y = b.Segments()[i];
    INFO("segment " << x.id);
    CHECK(x.id == y.id);
    CHECK(x.zeta == y.zeta);
    CHECK(x.level == y.level);
    CHECK(x.steps == y.steps);
    CHECK(x.r_hat == y.r_hat);
    CHECK(x.confidence == y.confidence);
    CHECK(x.source == y.source);
    CHECK(x.accesses == y.accesses);
    CHECK(x.last_access == y.last_access);
    CHECK(x.created == y.created);
  }
  CHECK(a.EpisodeClock() == b.EpisodeClock());
  CHECK(a.LevelClocks() == b.LevelClocks());
  CHECK(a.StageClocks() == b.StageClocks());
  CHECK(a.NextId() == b.NextId());
}

TEST_CASE("a graph survives GraphToJson and ParseGraph unchanged", "[memory][graph_file]") {
  const Graph g = FullGraph();
  SnapshotInfo info;
  info.iteration = 17;
  info.total_timesteps = 34816;
  const std::string text = GraphToJson(g, "doorkey", info);
  const GraphFile parsed = ParseGraph(text, "snapshot.json");
  CHECK(parsed.env == "doorkey");
  CheckSameGraph(g, parsed.graph);
  CHECK(GraphToJson(parsed.graph, "doorkey", info) == text);
  const SnapshotInfo back = ParseSnapshotInfo(text, "snapshot.json");
  CHECK(back.iteration == 17);
  CHECK(back.total_timesteps == 34816);
  // Without snapshot info the fields are absent.
  const std::string plain = GraphToJson(g, "doorkey");
  CHECK(ParseSnapshotInfo(plain, "x.json").iteration == -1);
  CHECK(ParseSnapshotInfo(plain, "x.json").total_timesteps == -1);
  CHECK(GraphToJson(ParseGraph(plain, "x.json").graph, "doorkey") == plain);
}

TEST_CASE("an empty graph and a FrozenLake graph round-trip", "[memory][graph_file]") {
  const Graph empty;
  const std::string text = GraphToJson(empty, "redball");
  const GraphFile parsed = ParseGraph(text, "empty.json");
  CHECK(parsed.env == "redball");
  CHECK(parsed.graph.Goals().empty());
  CHECK(parsed.graph.Segments().empty());
  CHECK(GraphToJson(parsed.graph, "redball") == text);

  Graph lake;
  GoalNode goal;
  goal.id = "g0";
  goal.text = "reach the goal";
  goal.tokens = ParseSubgoalTokens(goal.text);
  goal.final_goal = true;
  lake.AddGoal(goal);
  Segment s;
  s.zeta = "g0";
  s.level = 0;
  s.r_hat = 1.0;
  for (int a : {1, 2, 3, 0}) {
    env::SymbolicState st = State(a, 0, 0);
    st.num_doors = kLevelDoors;
    s.steps.push_back({st, a});
  }
  lake.Insert(s);
  const std::string lake_text = GraphToJson(lake, "frozenlake");
  CHECK(lake_text.find("\"down\"") != std::string::npos);
  CHECK(lake_text.find("\"up\"") != std::string::npos);
  const GraphFile back = ParseGraph(lake_text, "lake.json");
  CheckSameGraph(lake, back.graph);
  CHECK(GraphToJson(back.graph, "frozenlake") == lake_text);
}

TEST_CASE("SaveGraphFile and LoadGraphFile round-trip through a file", "[memory][graph_file]") {
  test::TempDir dir;
  const Graph g = FullGraph();
  SaveGraphFile(dir / "graph.json", g, "doorkey");
  const GraphFile back = LoadGraphFile(dir / "graph.json");
  CHECK(back.env == "doorkey");
  CheckSameGraph(g, back.graph);
  try {
    LoadGraphFile(dir / "missing.json");
    FAIL("a missing file was read");
  } catch (const std::exception& e) {
    CHECK_THAT(e.what(), Catch::Contains("missing.json"));
  }
}

TEST_CASE("a file's defaults fill what it leaves out", "[memory][graph_file]") {
  const std::string text = R"({"format": "mira-graph", "version": 1, "env": "doorkey",
    "goals": [{"id": "g0", "text": "reach the goal", "final": true},
              {"id": "k0", "text": "open the yellow door"}],
    "segments": [{"zeta": "k0", "level": "any", "source": "agent", "r_hat": 0.5,
                  "carrying": "key", "steps": [[1, 1, 0, "toggle"]]},
                 {"zeta": "g0", "level": 3, "source": "offline_llm",
                  "steps": [[2, 2, 1, "forward"]]}]})";
  const GraphFile f = ParseGraph(text, "defaults.json");
  const Graph& g = f.graph;
  REQUIRE(g.Goals().size() == 2);
  CHECK(g.FindGoal("k0")->tokens == ParseSubgoalTokens("open the yellow door"));
  CHECK_FALSE(g.FindGoal("k0")->final_goal);
  CHECK(g.FindGoal("g0")->final_goal);
  REQUIRE(g.Segments().size() == 2);
  const Segment& a = g.Segments()[0];
  CHECK(a.id == 1);
  CHECK_FALSE(a.level.has_value());
  CHECK(a.confidence == 1.0);
  CHECK(a.steps[0].state.carrying_type == env::kKey);
  CHECK(a.steps[0].state.carrying_colour == env::kGrey);  // no colour named: grey
  CHECK(a.steps[0].state.num_doors == kLevelDoors);
  CHECK(a.steps[0].action == env::kToggle);
  const Segment& b = g.Segments()[1];
  CHECK(b.id == 2);
  CHECK(b.level == std::optional<uint64_t>(3));
  CHECK(b.r_hat == kRHatUnknown);
  CHECK(b.accesses == 0);
  CHECK(b.last_access == -1);
  CHECK(b.created == 0);
  CHECK(g.EpisodeClock() == 0);
  CHECK(g.NextId() == 3);
}

TEST_CASE("a segment whose file left r_hat out writes back without it and reads again",
          "[memory][graph_file]") {
  // GraphToJson wrote "r_hat": -1 (the still-unknown marker), which ParseGraph refuses; found
  // by fuzzing.
  const std::string text = R"({"format": "mira-graph", "version": 1, "env": "doorkey",
    "goals": [{"id": "g0", "text": "reach the goal", "final": true}],
    "segments": [{"zeta": "g0", "level": 3, "source": "offline_llm",
                  "steps": [[2, 2, 1, "forward"]]}]})";
  const GraphFile f = ParseGraph(text, "unknown.json");
  const std::string written = GraphToJson(f.graph, f.env);
  CHECK_FALSE(json::parse(written)["segments"][0].contains("r_hat"));
  const GraphFile again = ParseGraph(written, "written.json");
  REQUIRE(again.graph.Segments().size() == 1);
  CHECK(again.graph.Segments()[0].r_hat == kRHatUnknown);
}

// A valid document to break one field at a time.
json BaseDocument() {
  return json::parse(R"({"format": "mira-graph", "version": 1, "env": "doorkey",
    "goals": [{"id": "g0", "text": "reach the goal", "final": true, "subgoals": ["k0"]},
              {"id": "k0", "text": "open the door", "tokens": ["door", "toggle"]}],
    "segments": [{"id": 4, "zeta": "k0", "level": 7, "source": "offline_llm",
                  "confidence": 0.9, "r_hat": 0.8,
                  "steps": [[1, 1, 0, "forward"], [2, 1, 0, "toggle"]]}]})");
}

// The message ParseGraph refuses `text` with ("" when it accepts it).
std::string ErrorOf(const std::string& text, const std::string& name = "prior.json") {
  try {
    ParseGraph(text, name);
  } catch (const core::RuntimeError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a core::RuntimeError: ") + e.what();
  }
  return "";
}

void CheckRefused(const json& doc, const std::vector<std::string>& parts) {
  const std::string error = ErrorOf(doc.dump());
  INFO("document: " << doc.dump());
  INFO("error: " << error);
  REQUIRE_FALSE(error.empty());
  CHECK(error.rfind("prior.json: ", 0) == 0);
  for (const std::string& p : parts) CHECK_THAT(error, Catch::Contains(p));
}

TEST_CASE("the base document of the refusal tests is valid", "[memory][graph_file]") {
  CHECK(ErrorOf(BaseDocument().dump()) == "");
}

TEST_CASE("files of another format or version are refused", "[memory][graph_file]") {
  json doc = BaseDocument();
  doc["version"] = 2;
  CheckRefused(doc, {"version 2"});
  doc["version"] = "1";
  CheckRefused(doc, {"version"});
  doc.erase("version");
  CheckRefused(doc, {"version"});
  doc = BaseDocument();
  doc["format"] = "mira-checkpoint";
  CheckRefused(doc, {"format"});
  doc.erase("format");
  CheckRefused(doc, {"format"});
  doc = BaseDocument();
  doc["env"] = "pong";
  CheckRefused(doc, {"unknown env 'pong'"});
  CheckRefused(json::array(), {"object"});
}

TEST_CASE("an unknown field is refused with the closest known name, naming file and node",
          "[memory][graph_file]") {
  json doc = BaseDocument();
  doc["segments"][0]["confidance"] = 0.2;  // would have been ignored, leaving c = 1
  CheckRefused(
      doc, {"prior.json: segment 4: unknown field \"confidance\"", "did you mean \"confidence\"?"});
  doc = BaseDocument();
  doc["segments"][0].erase("id");
  doc["segments"][0]["rhat"] = 0.5;
  CheckRefused(doc, {"segment #1: unknown field \"rhat\"; did you mean \"r_hat\"?"});
  doc = BaseDocument();
  doc["goals"][1]["subgoal"] = json::array();
  CheckRefused(doc, {"goal 'k0': unknown field \"subgoal\"; did you mean \"subgoals\"?"});
  doc = BaseDocument();
  doc["goals"][0].erase("id");
  doc["goals"][0]["idd"] = "g0";
  CheckRefused(doc, {"goal #1: unknown field \"idd\"; did you mean \"id\"?"});
  doc = BaseDocument();
  doc["episode_clok"] = 3;
  CheckRefused(doc,
               {"prior.json: unknown field \"episode_clok\"; did you mean \"episode_clock\"?"});
  // Nothing close: the known names are listed instead.
  doc = BaseDocument();
  doc["segments"][0]["weather"] = "sunny";
  CheckRefused(doc, {"unknown field \"weather\" (known: id, zeta, level"});
  // Every field the writer uses reads back (snapshots included).
  doc = BaseDocument();
  doc["iteration"] = 3;
  doc["total_timesteps"] = 300;
  doc["next_id"] = 9;
  doc["episode_clock"] = 2;
  doc["level_clocks"] = {{"7", 2}};
  doc["stage_clocks"] = {{"0", 2}, {"3", 1}};
  doc["segments"][0]["accesses"] = 1;
  doc["segments"][0]["last_access"] = 1;
  doc["segments"][0]["created"] = 0;
  doc["segments"][0]["carrying"] = "yellow key";
  doc["segments"][0]["doors"] = {"locked"};
  CHECK(ErrorOf(doc.dump()) == "");
}

TEST_CASE("stage clocks that are not a map of plan stages to counts are refused",
          "[memory][graph_file]") {
  json doc = BaseDocument();
  doc["stage_clocks"] = json::array({1, 2});
  CheckRefused(doc, {"\"stage_clocks\" must map plan stages to episode counts"});
  doc = BaseDocument();
  doc["stage_clocks"] = {{"door", 2}};
  CheckRefused(doc, {"stage_clocks", "\"door\" is not a plan stage"});
  doc = BaseDocument();
  doc["stage_clocks"] = {{"-1", 2}};
  CheckRefused(doc, {"\"-1\" is not a plan stage"});
  doc = BaseDocument();
  doc["stage_clocks"] = {{"2", "many"}};
  CheckRefused(doc, {"stage_clocks"});
}

TEST_CASE("text that is not JSON is refused", "[memory][graph_file]") {
  // 5e5555: a number no double holds, which nlohmann reports as out_of_range, not parse_error
  // (it escaped ParseGraph as a JSON exception; found by fuzzing).
  for (const char* text :
       {"", "{", "{\"format\": \"mira-graph\",}", "not json", "5e5555", "{\"next_id\": -1e999}"}) {
    const std::string error = ErrorOf(text);
    INFO("text: " << text << " error: " << error);
    CHECK(error.rfind("prior.json: ", 0) == 0);
    CHECK_THAT(error, Catch::Contains("JSON"));
  }
}

TEST_CASE("a step with an unknown action is refused naming segment and step",
          "[memory][graph_file]") {
  json doc = BaseDocument();
  doc["segments"][0]["steps"][1][3] = "jump";
  CheckRefused(doc, {"segment 4, step 2", "unknown action", "jump", "forward"});
  doc = BaseDocument();
  doc["segments"][0]["steps"][0][3] = 2;  // an index, not a name
  CheckRefused(doc, {"segment 4, step 1", "unknown action"});
  // FrozenLake has no "forward".
  doc = BaseDocument();
  doc["env"] = "frozenlake";
  CheckRefused(doc, {"segment 4, step 1", "unknown action", "forward"});
}

TEST_CASE("a segment serving an unknown goal is refused", "[memory][graph_file]") {
  json doc = BaseDocument();
  doc["segments"][0]["zeta"] = "k9";
  CheckRefused(doc, {"segment 4", "k9"});
  doc["segments"][0].erase("zeta");
  CheckRefused(doc, {"segment 4", "zeta"});
}

TEST_CASE("duplicate ids are refused", "[memory][graph_file]") {
  json doc = BaseDocument();
  doc["segments"].push_back(doc["segments"][0]);
  CheckRefused(doc, {"segment 4", "duplicate id"});
  doc = BaseDocument();
  doc["goals"].push_back({{"id", "k0"}, {"text", "go to the key"}});
  CheckRefused(doc, {"goal 'k0'", "duplicate"});
  doc = BaseDocument();
  doc["goals"].push_back({{"id", "g0"}, {"text", "go to the key"}});
  CheckRefused(doc, {"goal 'g0'", "duplicate"});
}

TEST_CASE("segments without ids get ids that do not collide with the file's",
          "[memory][graph_file]") {
  // The first segment has no id and the second one states id 1: either the file is read with
  // two distinct ids, or it is refused as bad input (a RuntimeError naming the file).
  json doc = BaseDocument();
  json first = doc["segments"][0];
  first.erase("id");
  json second = doc["segments"][0];
  second["id"] = 1;
  doc["segments"] = json::array({first, second});
  try {
    const GraphFile f = ParseGraph(doc.dump(), "prior.json");
    REQUIRE(f.graph.Segments().size() == 2);
    CHECK(f.graph.Segments()[0].id != f.graph.Segments()[1].id);
  } catch (const core::RuntimeError& e) {
    CHECK_THAT(e.what(), Catch::StartsWith("prior.json: "));
  } catch (const std::exception& e) {
    FAIL("refused with an internal error instead of a file error: " << e.what());
  }
}

TEST_CASE("confidence and r_hat outside 0 to 1 are refused", "[memory][graph_file]") {
  for (double bad : {1.5, -0.1, 1.0000001}) {
    json doc = BaseDocument();
    doc["segments"][0]["confidence"] = bad;
    CheckRefused(doc, {"segment 4", "confidence", "[0, 1]"});
    doc = BaseDocument();
    doc["segments"][0]["r_hat"] = bad;
    CheckRefused(doc, {"segment 4", "r_hat", "[0, 1]"});
  }
  json doc = BaseDocument();
  doc["segments"][0]["confidence"] = "high";
  CheckRefused(doc, {"segment 4", "confidence"});
  for (double good : {0.0, 1.0}) {
    doc = BaseDocument();
    doc["segments"][0]["confidence"] = good;
    doc["segments"][0]["r_hat"] = good;
    CHECK(ErrorOf(doc.dump()) == "");
  }
}

TEST_CASE("a level that is neither a seed nor any is refused", "[memory][graph_file]") {
  for (const json& bad : {json(-1), json("seven"), json(1.5), json(nullptr), json::array()}) {
    json doc = BaseDocument();
    doc["segments"][0]["level"] = bad;
    CheckRefused(doc, {"segment 4", "level"});
  }
  json doc = BaseDocument();
  doc["segments"][0].erase("level");
  CheckRefused(doc, {"segment 4", "level"});
}

TEST_CASE("a step outside any level or with a bad direction is refused", "[memory][graph_file]") {
  json doc = BaseDocument();
  doc["segments"][0]["steps"][1] = {16, 1, 0, "forward"};
  CheckRefused(doc, {"segment 4, step 2", "(16, 1)", "outside any level"});
  doc["segments"][0]["steps"][1] = {1, -1, 0, "forward"};
  CheckRefused(doc, {"segment 4, step 2", "outside any level"});
  doc["segments"][0]["steps"][1] = {1, 1, 4, "forward"};
  CheckRefused(doc, {"segment 4, step 2", "direction 4"});
  doc["segments"][0]["steps"][1] = {1, 1, "forward"};
  CheckRefused(doc, {"segment 4, step 2", "[x, y, dir, action]"});
  doc["segments"][0]["steps"] = json::array();
  CheckRefused(doc, {"segment 4", "steps"});
  // The largest grid's last cell is inside.
  doc["segments"][0]["steps"] = json::array({json::array({15, 15, 3, "left"})});
  CHECK(ErrorOf(doc.dump()) == "");
}

TEST_CASE("an unknown token or source is refused naming the node", "[memory][graph_file]") {
  json doc = BaseDocument();
  doc["goals"][1]["tokens"] = {"door", "opening"};
  CheckRefused(doc, {"goal 'k0'", "unknown token", "opening"});
  doc["goals"][1]["tokens"] = {"door", 3};
  CheckRefused(doc, {"goal 'k0'", "unknown token"});
  doc = BaseDocument();
  doc["segments"][0]["source"] = "human";
  CheckRefused(doc, {"segment 4", "unknown source 'human'"});
  doc = BaseDocument();
  doc["goals"][0]["subgoals"] = {"k0", "k7"};
  CheckRefused(doc, {"goal 'g0'", "k7"});
  doc = BaseDocument();
  doc["segments"][0]["carrying"] = "golden key";
  CheckRefused(doc, {"segment 4", "carrying", "golden key"});
  doc = BaseDocument();
  doc["segments"][0]["doors"] = {"ajar"};
  CheckRefused(doc, {"segment 4", "ajar"});
}

TEST_CASE("a goal whose final flag is not a boolean is refused naming the goal",
          "[memory][graph_file]") {
  json doc = BaseDocument();
  doc["goals"][0]["final"] = "yes";
  CheckRefused(doc, {"goal 'g0'", "final"});
}

// PrepareGraph on a generated DoorKey-5x5 level.
struct Level {
  env::EnvParams params;
  env::SymbolicState start;
};

Level DoorKey5(uint64_t seed) {
  Level l;
  l.params.name = "doorkey";
  l.params.size = 5;
  const auto e = env::MakeEnv(l.params);
  e->Reset(seed);
  l.start = e->Symbolic();
  return l;
}

// A document with one level-`seed` segment (id 3) of the given steps.
std::string OneSegment(uint64_t seed, const json& steps, const json& extra = json::object()) {
  json doc = {{"format", "mira-graph"},
              {"version", 1},
              {"env", "doorkey"},
              {"goals", {{{"id", "g0"}, {"text", "reach the goal"}, {"final", true}}}}};
  json seg = {
      {"id", 3}, {"zeta", "g0"}, {"level", seed}, {"source", "offline_llm"}, {"steps", steps}};
  for (const auto& [k, v] : extra.items()) seg[k] = v;
  doc["segments"] = json::array({seg});
  return doc.dump();
}

std::string PrepareError(const std::string& text, const env::EnvParams& params) {
  GraphFile f = ParseGraph(text, "prior.json");
  try {
    PrepareGraph(f.graph, params, "prior.json");
  } catch (const core::RuntimeError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a core::RuntimeError: ") + e.what();
  }
  return "";
}

TEST_CASE("PrepareGraph accepts a segment from the level's start", "[memory][graph_file]") {
  // A level where turning left at the start keeps the first subgoal (one phase).
  uint64_t seed = 0;
  for (;; ++seed) {
    REQUIRE(seed < 50);
    env::EnvParams p;
    p.name = "doorkey";
    p.size = 5;
    const auto e = env::MakeEnv(p);
    e->Reset(seed);
    const int stage = env::CurrentSubgoal(*e).stage;
    e->Step(env::kLeft);
    if (env::CurrentSubgoal(*e).stage == stage) break;
  }
  const Level l = DoorKey5(seed);
  const json steps = {{l.start.x, l.start.y, l.start.dir, "left"},
                      {l.start.x, l.start.y, (l.start.dir + 3) & 3, "right"}};
  GraphFile f = ParseGraph(OneSegment(seed, steps), "prior.json");
  PrepareGraph(f.graph, l.params, "prior.json");
  REQUIRE(f.graph.Segments().size() == 1);
  const Segment& s = f.graph.Segments()[0];
  CHECK(s.id == 3);
  CHECK(s.steps[0].state == l.start);  // the replayed state, doors filled in
  CHECK(s.r_hat == 0.0);               // two turns that end where they began: no progress
}

TEST_CASE("PrepareGraph refuses a first state outside the level or on a wall",
          "[memory][graph_file]") {
  const Level l = DoorKey5(0);
  std::string error =
      PrepareError(OneSegment(0, json::array({json::array({7, 2, 0, "forward"})})), l.params);
  CHECK(error.rfind("prior.json: segment 3, step 1: ", 0) == 0);
  CHECK_THAT(error, Catch::Contains("(7, 2)") && Catch::Contains("outside"));
  error = PrepareError(OneSegment(0, json::array({json::array({0, 0, 0, "forward"})})), l.params);
  CHECK(error.rfind("prior.json: segment 3, step 1: ", 0) == 0);
  CHECK_THAT(error, Catch::Contains("(0, 0)") && Catch::Contains("wall"));
  // Carrying an object the level does not have.
  error = PrepareError(
      OneSegment(0, json::array({json::array({l.start.x, l.start.y, l.start.dir, "left"})}),
                 {{"carrying", "red ball"}}),
      l.params);
  CHECK(error.rfind("prior.json: segment 3, step 1: ", 0) == 0);
  CHECK_THAT(error, Catch::Contains("red ball"));
  // Door states for more doors than the level has.
  error = PrepareError(
      OneSegment(0, json::array({json::array({l.start.x, l.start.y, l.start.dir, "left"})}),
                 {{"doors", json::array({"open", "open"})}}),
      l.params);
  CHECK(error.rfind("prior.json: segment 3, step 1: ", 0) == 0);
  CHECK_THAT(error, Catch::Contains("door"));
}

TEST_CASE("PrepareGraph refuses steps the actions do not lead to", "[memory][graph_file]") {
  const Level l = DoorKey5(0);
  // A left turn, then a step that claims the old direction.
  const json steps = {{l.start.x, l.start.y, l.start.dir, "left"},
                      {l.start.x, l.start.y, l.start.dir, "right"},
                      {l.start.x, l.start.y, l.start.dir, "right"}};
  const std::string error = PrepareError(OneSegment(0, steps), l.params);
  CHECK(error.rfind("prior.json: segment 3, step 2: the actions lead to ", 0) == 0);
  CHECK_THAT(error, Catch::Contains(fmt::format("facing {}", (l.start.dir + 3) & 3)));
}

TEST_CASE("PrepareGraph needs the r_hat of a segment of any level", "[memory][graph_file]") {
  const Level l = DoorKey5(0);
  json doc = json::parse(OneSegment(0, json::array({json::array({1, 1, 0, "left"})})));
  doc["segments"][0]["level"] = "any";
  std::string error = PrepareError(doc.dump(), l.params);
  CHECK(error.rfind("prior.json: segment 3", 0) == 0);
  CHECK_THAT(error, Catch::Contains("r_hat"));
  doc["segments"][0]["r_hat"] = 0.25;
  GraphFile f = ParseGraph(doc.dump(), "prior.json");
  PrepareGraph(f.graph, l.params, "prior.json");
  REQUIRE(f.graph.Segments().size() == 1);
  CHECK(f.graph.Segments()[0].r_hat == 0.25);
  CHECK(f.graph.Segments()[0].steps[0].state.num_doors == 0);  // no "level's own doors" left
}

}  // namespace
}  // namespace mira::memory
