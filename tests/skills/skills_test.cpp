// The skills layer: what the world model sees (against the env's own 7x7 observation), skills in
// words, and each skill on hand-built levels whose optimal behaviour a brute-force search gives.
#include "mira/skills/skills.h"

#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <deque>
#include <functional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "env/env_test_util.h"
#include "mira/core/rng.h"
#include "mira/env/minigrid.h"
#include "mira/skills/plan.h"

namespace mira::skills {
namespace {

using env::Cell;
using env::MiniGridEnv;
using env::MiniGridState;
using env::Pos;
using env::Task;
using env::testing::Loaded;
using env::testing::Parse;

using CellSet = std::set<std::pair<int, int>>;

MiniGridEnv Level(const std::string& name, uint64_t seed, int size = 0) {
  env::EnvParams p;
  p.name = name;
  p.size = size;
  MiniGridEnv e(p);
  e.Reset(seed);
  return e;
}

// `state` with the agent at (x, y) facing `dir`, loaded into an env.
MiniGridEnv WithAgent(MiniGridState state, int x, int y, int dir, Cell carrying = env::kEmptyCell) {
  state.agent_pos = {x, y};
  state.agent_dir = dir;
  state.carrying = carrying;
  return Loaded(state);
}

bool EndsWith(const std::string& text, const std::string& end) {
  return text.size() >= end.size() && text.compare(text.size() - end.size(), end.size(), end) == 0;
}

bool Overlappable(const Cell& c) {
  return c.type == env::kEmpty || c.type == env::kGoal || c.type == env::kLava ||
         c.type == env::kFloor || (c.type == env::kDoor && c.state == env::kOpen);
}

bool IsObjectType(uint8_t t) {
  return t == env::kDoor || t == env::kKey || t == env::kBall || t == env::kBox || t == env::kGoal;
}

// Spec 5.1 written out: the world cell view cell (vx, vy) shows; r = (-f.y, f.x).
Pos ViewToWorld(const MiniGridEnv& e, int vx, int vy) {
  const Pos a = e.AgentPos();
  const Pos f = env::kDirVec[e.Direction()];
  const Pos r{-f.y, f.x};
  return {a.x + f.x * (6 - vy) + r.x * (vx - 3), a.y + f.y * (6 - vy) + r.y * (vx - 3)};
}

// The in-grid cells the env's symbolic observation shows (type != unseen).
CellSet VisibleCells(const MiniGridEnv& e) {
  std::array<uint8_t, env::kSymbolicObsSize> obs{};
  e.WriteSymbolicObs(obs.data());
  CellSet out;
  for (int vx = 0; vx < 7; ++vx) {
    for (int vy = 0; vy < 7; ++vy) {
      if (obs[static_cast<size_t>((vx * 7 + vy) * 3)] == env::kUnseen) continue;
      const Pos p = ViewToWorld(e, vx, vy);
      if (e.Core().InGrid(p.x, p.y)) out.insert({p.x, p.y});
    }
  }
  return out;
}

// Every in-grid cell of `world` is seen exactly when it is in `expected`, and a seen cell is the
// true cell (the agent's own cell included: the model keeps the grid's cell, not the carried
// object the observation shows there). Off-grid cells are never seen.
void CheckWorld(const WorldModel& world, const MiniGridEnv& e, const CellSet& expected) {
  int objects = 0;
  for (int y = -1; y <= e.Height(); ++y) {
    for (int x = -1; x <= e.Width(); ++x) {
      INFO("cell (" << x << ", " << y << ") agent at (" << e.AgentPos().x << ", " << e.AgentPos().y
                    << ") dir " << e.Direction());
      if (!e.Core().InGrid(x, y)) {
        REQUIRE_FALSE(world.Seen(x, y));
        continue;
      }
      REQUIRE(world.Seen(x, y) == (expected.count({x, y}) == 1));
      if (world.Seen(x, y)) {
        REQUIRE(world.At(x, y).SameEncoding(e.CellAt(x, y)));
        objects += IsObjectType(world.At(x, y).type) ? 1 : 0;
      } else {
        REQUIRE(world.At(x, y) == env::kGreyWall);
      }
    }
  }
  REQUIRE(world.ObjectsKnown() == objects);
}

// One view on a fresh model against the observation bytes themselves.
void CheckOneView(const MiniGridEnv& e) {
  WorldModel world;
  world.Observe(e, false);
  const CellSet visible = VisibleCells(e);
  // The agent's own cell and the one ahead are always visible.
  const Pos a = e.AgentPos();
  const Pos f = env::kDirVec[e.Direction()];
  REQUIRE(visible.count({a.x, a.y}) == 1);
  if (e.Core().InGrid(a.x + f.x, a.y + f.y)) REQUIRE(visible.count({a.x + f.x, a.y + f.y}) == 1);
  CheckWorld(world, e, visible);
  std::array<uint8_t, env::kSymbolicObsSize> obs{};
  e.WriteSymbolicObs(obs.data());
  for (int vx = 0; vx < 7; ++vx) {
    for (int vy = 0; vy < 6; ++vy) {  // the agent's row 6 but its own cell compare below
      const uint8_t* c = &obs[static_cast<size_t>((vx * 7 + vy) * 3)];
      const Pos p = ViewToWorld(e, vx, vy);
      if (c[0] == env::kUnseen || !e.Core().InGrid(p.x, p.y)) continue;
      REQUIRE(world.At(p.x, p.y).SameEncoding(Cell{c[0], c[1], c[2], 0}));
    }
    const Pos p = ViewToWorld(e, vx, 6);
    const uint8_t* c = &obs[static_cast<size_t>((vx * 7 + 6) * 3)];
    if (vx != 3 && c[0] != env::kUnseen && e.Core().InGrid(p.x, p.y)) {
      REQUIRE(world.At(p.x, p.y).SameEncoding(Cell{c[0], c[1], c[2], 0}));
    }
  }
}

// Fewest left / right / forward actions from the agent's pose until done(x, y, dir), walking on
// empty cells, open doors and goals (a breadth-first search over poses on the true grid); -1
// when no pose reachable satisfies it.
int FewestActions(const MiniGridEnv& e, const std::function<bool(int, int, int)>& done) {
  const int w = e.Width(), h = e.Height();
  const auto walkable = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= w || y >= h) return false;
    const Cell& c = e.CellAt(x, y);
    return c.type == env::kEmpty || c.type == env::kGoal ||
           (c.type == env::kDoor && c.state == env::kOpen);
  };
  std::vector<int> dist(static_cast<size_t>(w * h * 4), -1);
  const auto slot = [&](int x, int y, int d) { return static_cast<size_t>((y * w + x) * 4 + d); };
  std::deque<std::array<int, 3>> queue;
  const Pos a = e.AgentPos();
  dist[slot(a.x, a.y, e.Direction())] = 0;
  queue.push_back({a.x, a.y, e.Direction()});
  while (!queue.empty()) {
    const auto [x, y, d] = queue.front();
    queue.pop_front();
    const int here = dist[slot(x, y, d)];
    if (done(x, y, d)) return here;
    // A goal ends the episode: nothing goes on from it.
    if (e.CellAt(x, y).type == env::kGoal) continue;
    const std::array<std::array<int, 3>, 3> next = {
        {{x, y, (d + 3) % 4},
         {x, y, (d + 1) % 4},
         {x + env::kDirVec[d].x, y + env::kDirVec[d].y, d}}};
    for (const auto& [nx, ny, nd] : next) {
      if (!walkable(nx, ny) || dist[slot(nx, ny, nd)] >= 0) continue;
      dist[slot(nx, ny, nd)] = here + 1;
      queue.push_back({nx, ny, nd});
    }
  }
  return -1;
}

// Fewest actions until the agent faces a cell satisfying `pred`.
int FewestToFace(const MiniGridEnv& e, const std::function<bool(const Cell&)>& pred) {
  return FewestActions(e, [&](int x, int y, int d) {
    const int fx = x + env::kDirVec[d].x, fy = y + env::kDirVec[d].y;
    return e.Core().InGrid(fx, fy) && pred(e.CellAt(fx, fy));
  });
}

std::function<bool(const Cell&)> Is(uint8_t type, int colour) {
  return [type, colour](const Cell& c) {
    return c.type == type && (colour < 0 || c.colour == colour);
  };
}

// What running one skill to its end did.
struct Run {
  SkillStatus status = SkillStatus::kRunning;
  std::string why;
  std::vector<int> actions;
  double reward = 0.0;
  bool terminated = false;
};

// Runs `skill` in `e` with a runner capped at `cap`, observing after every action.
Run RunSkill(MiniGridEnv& e, WorldModel& world, const Skill& skill, int cap, bool full) {
  world.Observe(e, full);
  SkillRunner runner;
  runner.Start(skill, world, cap);
  Run out;
  for (;;) {
    const SkillStep step = runner.Step(e, world);
    if (step.status != SkillStatus::kRunning) {
      out.status = step.status;
      out.why = step.why;
      REQUIRE(runner.Steps() == static_cast<int>(out.actions.size()));
      return out;
    }
    REQUIRE_FALSE(e.Done());  // a running skill never acts after the episode ended
    REQUIRE(step.action >= 0);
    REQUIRE(step.action < env::kNumMiniGridActions);
    const env::StepResult r = e.Step(step.action);
    out.actions.push_back(step.action);
    out.reward += r.reward;
    out.terminated = out.terminated || r.terminated;
    world.Observe(e, full);
  }
}

Run RunSkill(MiniGridEnv& e, const Skill& skill, int cap = 200, bool full = true) {
  WorldModel world;
  return RunSkill(e, world, skill, cap, full);
}

int CountCells(const MiniGridEnv& e, const std::function<bool(const Cell&)>& pred) {
  int n = 0;
  for (int y = 0; y < e.Height(); ++y) {
    for (int x = 0; x < e.Width(); ++x) n += pred(e.CellAt(x, y)) ? 1 : 0;
  }
  return n;
}

bool Facing(const MiniGridEnv& e, const std::function<bool(const Cell&)>& pred) {
  const Pos a = e.AgentPos();
  const Pos f = env::kDirVec[e.Direction()];
  return pred(e.CellAt(a.x + f.x, a.y + f.y));
}

// A room of four objects and a wall stub: no goal, so no walk ends the episode.
MiniGridState ObjectRoom() {
  return Parse(Task::kDoorKey, {"WWWWWWWWWWWWWWWWWW",  //
                                "WW              WW",  //
                                "WW  KY      AR  WW",  //
                                "WW      WW      WW",  //
                                "WW  BP  WW  KB  WW",  //
                                "WW          >>  WW",  //
                                "WWWWWWWWWWWWWWWWWW"});
}

// Every pose (x, y, dir) of the agent on an empty cell of `s`.
std::vector<std::array<int, 3>> EmptyPoses(const MiniGridState& s) {
  std::vector<std::array<int, 3>> out;
  for (int y = 0; y < s.height; ++y) {
    for (int x = 0; x < s.width; ++x) {
      if (s.At(x, y).type != env::kEmpty) continue;
      for (int d = 0; d < 4; ++d) out.push_back({x, y, d});
    }
  }
  return out;
}

const Skill kExplore{SkillKind::kExplore, 0, -1};

// ---------------------------------------------------------------------------------------------
// WorldModel

TEST_CASE("one partial view marks seen exactly the cells the 7x7 observation shows, as they are",
          "[skills][world]") {
  struct Case {
    const char* name;
    int size;
  };
  for (const Case c :
       {Case{"doorkey", 5}, Case{"doorkey", 8}, Case{"doorkey", 16}, Case{"lavacrossing", 9},
        Case{"redbluedoors", 6}, Case{"redbluedoors", 8}, Case{"distracted_doorkey", 0}}) {
    for (uint64_t seed = 0; seed < 4; ++seed) {
      const MiniGridEnv level = Level(c.name, seed, c.size);
      MiniGridState s = level.ExportState();
      // Every pose: each direction, against every wall, on goals, lava and open doors too.
      for (int y = 0; y < s.height; ++y) {
        for (int x = 0; x < s.width; ++x) {
          if (!Overlappable(s.At(x, y))) continue;
          for (int d = 0; d < 4; ++d) {
            INFO(c.name << " " << c.size << " seed " << seed);
            CheckOneView(WithAgent(s, x, y, d));
            // Carrying something shows it in the agent's cell; the model keeps the grid's cell.
            CheckOneView(WithAgent(s, x, y, d, Cell{env::kBall, env::kPurple, 0, 0}));
          }
        }
      }
    }
  }
}

TEST_CASE("observing along random walks keeps every seen cell true and the union of the views",
          "[skills][world]") {
  core::Rng rng(7);
  for (const std::string name : {"doorkey", "lavacrossing", "redbluedoors"}) {
    // 3000 random actions per task, a new level whenever an episode ends.
    uint64_t seed = 0;
    MiniGridEnv e = Level(name, seed);
    WorldModel world;
    CellSet seen;
    int doors_opened = 0, pickups = 0;
    for (int t = 0; t < 3000; ++t) {
      if (e.Done()) {
        e = Level(name, ++seed);
        world.Reset();
        seen.clear();
      }
      INFO(name << " level " << seed << " step " << t);
      CheckOneView(e);
      world.Observe(e, false);
      const CellSet now = VisibleCells(e);
      seen.insert(now.begin(), now.end());
      // Objects only change in front of the agent, which is always in view, so the cells
      // remembered from earlier views are still true.
      CheckWorld(world, e, seen);
      // Random actions, with pickups, drops and toggles so keys move and doors open.
      const int action = static_cast<int>(rng.UniformInt(0, 6));
      const Pos ahead{e.AgentPos().x + env::kDirVec[e.Direction()].x,
                      e.AgentPos().y + env::kDirVec[e.Direction()].y};
      const Cell front_before = e.CellAt(ahead.x, ahead.y);
      const uint8_t held_before = e.Carrying().type;
      e.Step(action);
      pickups += held_before == env::kEmpty && e.Carrying().type != env::kEmpty ? 1 : 0;
      const Cell& front_after = e.CellAt(ahead.x, ahead.y);
      doors_opened += front_before.type == env::kDoor && front_before.state != env::kOpen &&
                              front_after.state == env::kOpen
                          ? 1
                          : 0;
    }
    INFO(name << ": " << seed + 1 << " levels, " << pickups << " pickups, " << doors_opened
              << " doors opened");
    CHECK(seed >= 1);
    if (name == "doorkey") CHECK(pickups > 0);
  }
}

TEST_CASE("full observability sees the whole grid and Reset forgets it", "[skills][world]") {
  for (const std::string name : {"doorkey", "lavacrossing", "redbluedoors", "distracted_doorkey"}) {
    for (uint64_t seed = 0; seed < 5; ++seed) {
      const MiniGridEnv e = Level(name, seed);
      WorldModel world;
      world.Observe(e, true);
      CellSet all;
      for (int y = 0; y < e.Height(); ++y) {
        for (int x = 0; x < e.Width(); ++x) all.insert({x, y});
      }
      CheckWorld(world, e, all);
      const int objects = CountCells(e, [](const Cell& c) { return IsObjectType(c.type); });
      CHECK(world.ObjectsKnown() == objects);
      CHECK(objects >= 1);
      const env::GridCore known = world.Known(e);
      for (int y = 0; y < e.Height(); ++y) {
        for (int x = 0; x < e.Width(); ++x) CHECK(known.At(x, y).SameEncoding(e.CellAt(x, y)));
      }
      world.Reset();
      CheckWorld(world, e, {});
      CHECK(world.ObjectsKnown() == 0);
    }
  }
}

TEST_CASE("the known grid is walls wherever the agent has not looked", "[skills][world]") {
  const MiniGridEnv e = WithAgent(ObjectRoom(), 6, 5, 0);
  WorldModel world;
  world.Observe(e, false);
  const env::GridCore known = world.Known(e);
  CHECK(known.AgentPos() == e.AgentPos());
  CHECK(known.dir == e.Direction());
  for (int y = 0; y < e.Height(); ++y) {
    for (int x = 0; x < e.Width(); ++x) {
      CHECK(known.At(x, y) == (world.Seen(x, y) ? world.At(x, y) : env::kGreyWall));
    }
  }
  // Facing east from (6, 5) the key at (2, 2) is behind the agent.
  CHECK_FALSE(world.Seen(2, 2));
  CHECK(world.Seen(7, 5));
}

TEST_CASE("a world model saves and loads exactly and refuses bytes of the wrong size",
          "[skills][world]") {
  MiniGridEnv e = Level("doorkey", 3, 8);
  WorldModel world;
  world.Observe(e, false);
  e.Step(env::kLeft);
  world.Observe(e, false);
  e.Step(env::kForward);
  world.Observe(e, false);
  const std::string bytes = world.Save();
  WorldModel back;
  back.Observe(Level("lavacrossing", 1), true);  // whatever it knew before is replaced
  back.Load(bytes);
  CHECK(back.Save() == bytes);
  CHECK(back.ObjectsKnown() == world.ObjectsKnown());
  for (int y = -2; y < e.Height() + 2; ++y) {
    for (int x = -2; x < e.Width() + 2; ++x) {
      CHECK(back.Seen(x, y) == world.Seen(x, y));
      CHECK(back.At(x, y) == world.At(x, y));
    }
  }
  // An empty model round-trips as well.
  WorldModel empty, empty_back;
  empty_back.Load(empty.Save());
  CHECK(empty_back.ObjectsKnown() == 0);
  CHECK_FALSE(empty_back.Seen(1, 1));

  WorldModel refused;
  refused.Observe(e, false);
  CHECK_THROWS_AS(refused.Load(bytes.substr(1)), std::invalid_argument);
  CHECK_THROWS_AS(refused.Load(bytes + "x"), std::invalid_argument);
  CHECK_THROWS_AS(refused.Load(""), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Skills in words

TEST_CASE("every skill reads back from its own words", "[skills][text]") {
  std::vector<Skill> all = {kExplore, {SkillKind::kGoToGoal, env::kGoal, -1}};
  for (int colour = -1; colour < env::kNumColours; ++colour) {
    for (uint8_t t : {env::kKey, env::kBall, env::kBox, env::kDoor}) {
      all.push_back({SkillKind::kGoTo, t, colour});
    }
    for (uint8_t t : {env::kKey, env::kBall, env::kBox}) {
      all.push_back({SkillKind::kPickup, t, colour});
    }
    for (uint8_t t : std::array<uint8_t, 4>{0, env::kKey, env::kBall, env::kBox}) {
      all.push_back({SkillKind::kDrop, t, colour});
    }
    all.push_back({SkillKind::kOpen, env::kDoor, colour});
  }
  std::set<std::string> texts;
  for (const Skill& s : all) {
    const std::string text = SkillText(s);
    INFO(text);
    texts.insert(text);
    std::string why;
    const std::optional<Skill> back = ParseSkill(text, &why);
    REQUIRE(back.has_value());
    CHECK(*back == s);
    CHECK(why.empty());
    // Case does not matter.
    std::string upper;
    for (char ch : text) upper += static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    CHECK(ParseSkill(upper, nullptr) == back);
  }
  CHECK(texts.size() == all.size());  // no two skills share words
  CHECK(SkillText({SkillKind::kGoTo, env::kBall, env::kRed}) == "go to the red ball");
  CHECK(SkillText({SkillKind::kPickup, env::kKey, env::kYellow}) == "pick up the yellow key");
  CHECK(SkillText({SkillKind::kDrop, env::kBox, env::kPurple}) == "drop the purple box");
  CHECK(SkillText({SkillKind::kDrop, 0, -1}) == "drop the object");
  CHECK(SkillText({SkillKind::kOpen, env::kDoor, env::kYellow}) == "open the yellow door");
  CHECK(SkillText({SkillKind::kOpen, env::kDoor, -1}) == "open the door");
  CHECK(SkillText({SkillKind::kGoToGoal, env::kGoal, -1}) == "go to the goal");
  CHECK(SkillText(kExplore) == "explore");
  CHECK(WithoutColour({SkillKind::kPickup, env::kKey, env::kGrey}) ==
        Skill{SkillKind::kPickup, env::kKey, -1});
}

TEST_CASE("skills read from their synonyms", "[skills][text]") {
  const std::vector<std::pair<std::string, Skill>> cases = {
      {"get the key", {SkillKind::kPickup, env::kKey, -1}},
      {"unlock the red door", {SkillKind::kOpen, env::kDoor, env::kRed}},
      {"toggle the door", {SkillKind::kOpen, env::kDoor, -1}},
      {"reach the goal", {SkillKind::kGoToGoal, env::kGoal, -1}},
      {"get to the green goal", {SkillKind::kGoToGoal, env::kGoal, -1}},
      {"walk onto the green square", {SkillKind::kGoToGoal, env::kGoal, -1}},
      {"grab the blue ball", {SkillKind::kPickup, env::kBall, env::kBlue}},
      {"search the room", kExplore},
      {"look around", kExplore},
      {"Explore the level.", kExplore},
      {"take the grey box", {SkillKind::kPickup, env::kBox, env::kGrey}},
      {"put down the key", {SkillKind::kDrop, env::kKey, -1}},
      {"approach the purple door", {SkillKind::kGoTo, env::kDoor, env::kPurple}},
      {"walk to the green ball", {SkillKind::kGoTo, env::kBall, env::kGreen}},
      {"  Pick up the YELLOW key!  ", {SkillKind::kPickup, env::kKey, env::kYellow}},
      {"open the yellow door with the yellow key", {SkillKind::kOpen, env::kDoor, env::kYellow}},
      {"use the key to open the door", {SkillKind::kOpen, env::kDoor, -1}},
      {"go to the door next to the key", {SkillKind::kGoTo, env::kDoor, -1}},
      {"pick up the box beside the ball", {SkillKind::kPickup, env::kBox, -1}},
  };
  for (const auto& [text, expected] : cases) {
    INFO(text);
    std::string why;
    const std::optional<Skill> s = ParseSkill(text, &why);
    INFO(why);
    REQUIRE(s.has_value());
    CHECK(*s == expected);
  }
}

TEST_CASE("words that name no single skill are refused with the reason", "[skills][text]") {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"pick up the red blue key", "two colours"},
      {"go to the yellow ball near the green box", "two colours"},
      {"pick up", "names no object"},
      {"go to the red thing", "names no object"},
      {"open the key", "not a door"},
      {"toggle the ball", "not a door"},
      {"", "none of the skills"},
      {"dance", "none of the skills"},
      {"the red key", "none of the skills"},
  };
  for (const auto& [text, reason] : cases) {
    INFO("'" << text << "'");
    std::string why;
    CHECK_FALSE(ParseSkill(text, &why).has_value());
    INFO(why);
    CHECK(why.find(reason) != std::string::npos);
    std::string quoted = "'";
    quoted += text;
    quoted += "'";
    CHECK(why.find(quoted) == 0);  // the reason quotes the words
    CHECK_FALSE(ParseSkill(text, nullptr).has_value());
  }
  // Colour words inside other words are not colours.
  CHECK(ParseSkill("pick up the key (ordered first)", nullptr) ==
        Skill{SkillKind::kPickup, env::kKey, -1});
}

// ---------------------------------------------------------------------------------------------
// Skills acting on hand-built levels

TEST_CASE("go to an object takes the fewest actions and ends facing it", "[skills][act]") {
  const MiniGridState room = ObjectRoom();
  const std::vector<Skill> skills = {
      {SkillKind::kGoTo, env::kKey, env::kYellow}, {SkillKind::kGoTo, env::kBall, env::kRed},
      {SkillKind::kGoTo, env::kBox, env::kPurple}, {SkillKind::kGoTo, env::kKey, env::kBlue},
      {SkillKind::kGoTo, env::kKey, -1},           {SkillKind::kGoTo, 0, -1}};
  int runs = 0, total_actions = 0;
  for (const auto& [x, y, d] : EmptyPoses(room)) {
    for (const Skill& s : skills) {
      MiniGridEnv e = WithAgent(room, x, y, d);
      const auto target = [&](const Cell& c) {
        return (s.type == 0 ? c.type == env::kKey || c.type == env::kBall || c.type == env::kBox
                            : c.type == s.type) &&
               (s.colour < 0 || c.colour == s.colour);
      };
      const int fewest = FewestToFace(e, target);
      REQUIRE(fewest >= 0);
      INFO(SkillText(s) << " from (" << x << ", " << y << ") dir " << d);
      const Run run = RunSkill(e, s);
      REQUIRE(run.status == SkillStatus::kDone);
      CHECK(static_cast<int>(run.actions.size()) == fewest);
      CHECK(Facing(e, target));
      CHECK(SkillDone(s, e));
      for (int a : run.actions) CHECK((a == env::kLeft || a == env::kRight || a == env::kForward));
      ++runs;
      total_actions += fewest;
    }
  }
  CHECK(runs > 100);
  CHECK(total_actions > runs);  // mostly real walks, not already there
}

TEST_CASE("pick up walks the fewest actions, picks up once and ends carrying it", "[skills][act]") {
  const MiniGridState room = ObjectRoom();
  for (const auto& [x, y, d] : EmptyPoses(room)) {
    for (const Skill& s : {Skill{SkillKind::kPickup, env::kKey, env::kYellow},
                           Skill{SkillKind::kPickup, env::kBall, env::kRed},
                           Skill{SkillKind::kPickup, env::kBox, env::kPurple}}) {
      MiniGridEnv e = WithAgent(room, x, y, d);
      INFO(SkillText(s) << " from (" << x << ", " << y << ") dir " << d);
      const int fewest = FewestToFace(e, Is(s.type, s.colour));
      REQUIRE(s.CanStart(e, [&] {
        WorldModel w;
        w.Observe(e, true);
        return w;
      }()));
      const Run run = RunSkill(e, s);
      REQUIRE(run.status == SkillStatus::kDone);
      CHECK(static_cast<int>(run.actions.size()) == fewest + 1);
      CHECK(run.actions.back() == env::kPickup);
      CHECK(e.Carrying().type == s.type);
      CHECK(e.Carrying().colour == s.colour);
      CHECK(CountCells(e, Is(s.type, s.colour)) == 0);
      CHECK(SkillDone(s, e));
    }
  }
}

TEST_CASE("pick up with full hands drops what it holds first", "[skills][act]") {
  const MiniGridState room = ObjectRoom();
  const Skill pickup{SkillKind::kPickup, env::kKey, env::kYellow};
  const Cell ball{env::kBall, env::kGreen, 0, 0};
  SECTION("facing an empty cell it drops at once") {
    MiniGridEnv e = WithAgent(room, 6, 5, 2, ball);  // facing west onto (5, 5), empty
    WorldModel world;
    world.Observe(e, true);
    CHECK(SkillAction(pickup, e, world).action == env::kDrop);
    const Run run = RunSkill(e, pickup);
    REQUIRE(run.status == SkillStatus::kDone);
    CHECK(run.actions.front() == env::kDrop);
    CHECK(e.CellAt(5, 5).SameEncoding(ball));
    CHECK(e.Carrying().type == env::kKey);
    CHECK(std::count(run.actions.begin(), run.actions.end(), env::kDrop) == 1);
  }
  SECTION("from every pose it ends with the key and the ball left in the room") {
    for (const auto& [x, y, d] : EmptyPoses(room)) {
      MiniGridEnv e = WithAgent(room, x, y, d, ball);
      INFO("from (" << x << ", " << y << ") dir " << d);
      const Run run = RunSkill(e, pickup);
      REQUIRE(run.status == SkillStatus::kDone);
      CHECK(e.Carrying().type == env::kKey);
      CHECK(e.Carrying().colour == env::kYellow);
      CHECK(CountCells(e, [&](const Cell& c) { return c.SameEncoding(ball); }) == 1);
      CHECK(std::count(run.actions.begin(), run.actions.end(), env::kDrop) == 1);
    }
  }
  SECTION("it does not drop onto the only way to the key") {
    // A one-cell corridor: dropping ahead would wall the key off; behind the agent is room.
    const MiniGridState corridor = Parse(Task::kDoorKey, {"WWWWWWWWWWWWWW",  //
                                                          "WW  >>    KYWW",  //
                                                          "WWWWWWWWWWWWWW"});
    MiniGridEnv e = WithAgent(corridor, 2, 1, 0, ball);
    const Run run = RunSkill(e, pickup);
    INFO(run.why);
    REQUIRE(run.status == SkillStatus::kDone);
    CHECK(e.Carrying().type == env::kKey);
    CHECK(e.CellAt(1, 1).SameEncoding(ball));
    // Turn around (2), drop, turn back (2), two steps, pick up.
    CHECK(run.actions.size() == 8);
  }
}

TEST_CASE("open fails at a locked door without its key and opens it with the key",
          "[skills][act]") {
  const MiniGridState level = Parse(Task::kDoorKey, {"WWWWWWWWWWWWWW",  //
                                                     "WW      WW  WW",  //
                                                     "WW  KY  WW  WW",  //
                                                     "WW      LY  WW",  //
                                                     "WW      WW  WW",  //
                                                     "WWWWWWWWWWWWWW"});
  const Skill open{SkillKind::kOpen, env::kDoor, env::kYellow};
  const Cell key{env::kKey, env::kYellow, 0, 0};
  const auto door = Is(env::kDoor, env::kYellow);
  SECTION("facing the door with empty hands") {
    MiniGridEnv e = WithAgent(level, 3, 3, 0);
    WorldModel world;
    world.Observe(e, true);
    CHECK_FALSE(open.CanStart(e, world));
    const Run run = RunSkill(e, open);
    CHECK(run.status == SkillStatus::kFailed);
    CHECK(run.actions.empty());
    CHECK(run.why.find("locked") != std::string::npos);
    CHECK(run.why.find("yellow door") != std::string::npos);
    CHECK(run.why.find("key") != std::string::npos);
    CHECK(e.CellAt(4, 3).state == env::kLocked);
  }
  SECTION("with the wrong key it walks up and fails there") {
    MiniGridEnv e = WithAgent(level, 1, 1, 1, Cell{env::kKey, env::kRed, 0, 0});
    const int fewest = FewestToFace(e, door);
    const Run run = RunSkill(e, open);
    CHECK(run.status == SkillStatus::kFailed);
    CHECK(static_cast<int>(run.actions.size()) == fewest);
    CHECK(run.why.find("locked") != std::string::npos);
  }
  SECTION("carrying the key from every pose: the fewest steps, then toggle") {
    for (const auto& [x, y, d] : EmptyPoses(level)) {
      if (x > 3) continue;  // the agent's side of the door
      MiniGridEnv e = WithAgent(level, x, y, d, key);
      INFO("from (" << x << ", " << y << ") dir " << d);
      WorldModel world;
      world.Observe(e, true);
      CHECK(open.CanStart(e, world));
      CHECK(Skill{SkillKind::kOpen, env::kDoor, -1}.CanStart(e, world));
      const int fewest = FewestToFace(e, door);
      const Run run = RunSkill(e, open);
      REQUIRE(run.status == SkillStatus::kDone);
      CHECK(static_cast<int>(run.actions.size()) == fewest + 1);
      CHECK(run.actions.back() == env::kToggle);
      CHECK(e.CellAt(4, 3).state == env::kOpen);
      CHECK(SkillDone(open, e));
    }
  }
  SECTION("a closed door needs no key") {
    MiniGridState closed = level;
    closed.At(4, 3).state = env::kClosed;
    MiniGridEnv e = WithAgent(closed, 1, 4, 3);
    WorldModel world;
    world.Observe(e, true);
    CHECK(open.CanStart(e, world));
    const Run run = RunSkill(e, open);
    REQUIRE(run.status == SkillStatus::kDone);
    CHECK(static_cast<int>(run.actions.size()) ==
          FewestToFace(WithAgent(closed, 1, 4, 3), door) + 1);
    CHECK(e.CellAt(4, 3).state == env::kOpen);
  }
  SECTION("a door of another colour is not there to open") {
    MiniGridEnv e = WithAgent(level, 3, 3, 0, Cell{env::kKey, env::kRed, 0, 0});
    const Skill red{SkillKind::kOpen, env::kDoor, env::kRed};
    WorldModel world;
    world.Observe(e, true);
    CHECK_FALSE(red.CanStart(e, world));
    const Run run = RunSkill(e, red);
    CHECK(run.status == SkillStatus::kFailed);
    CHECK(run.actions.empty());
    CHECK(run.why == "the red door is not known");
  }
}

TEST_CASE("drop turns to face an empty cell and drops there", "[skills][act]") {
  const MiniGridState level = Parse(Task::kDoorKey, {"WWWWWWWWWWWW",  //
                                                     "WW    BP  WW",  //
                                                     "WW  OB    WW",  //
                                                     "WW    AR  WW",  //
                                                     "WWWWWWWWWWWW"});
  const Skill drop{SkillKind::kDrop, 0, -1};
  const Cell key{env::kKey, env::kYellow, 0, 0};
  int moved = 0;
  for (const auto& [x, y, d] : EmptyPoses(level)) {
    MiniGridEnv e = WithAgent(level, x, y, d, key);
    INFO("from (" << x << ", " << y << ") dir " << d);
    // Only a truly empty cell takes a drop (not the open door at (2, 2)).
    const int fewest = FewestToFace(e, [](const Cell& c) { return c.type == env::kEmpty; });
    REQUIRE(fewest >= 0);
    const Run run = RunSkill(e, drop);
    REQUIRE(run.status == SkillStatus::kDone);
    CHECK(static_cast<int>(run.actions.size()) == fewest + 1);
    CHECK(run.actions.back() == env::kDrop);
    CHECK(e.Carrying().type == env::kEmpty);
    CHECK(Facing(e, [&](const Cell& c) { return c.SameEncoding(key); }));
    moved += fewest > 0 ? 1 : 0;
  }
  CHECK(moved > 0);
  // Empty hands: nothing to do, and it cannot start.
  MiniGridEnv e = WithAgent(level, 1, 1, 0);
  WorldModel world;
  world.Observe(e, true);
  CHECK_FALSE(drop.CanStart(e, world));
  CHECK(SkillAction(drop, e, world).status == SkillStatus::kDone);
}

TEST_CASE("go to the goal walks the fewest actions around lava and ends the episode in success",
          "[skills][act]") {
  const MiniGridState level = Parse(Task::kLavaCrossing,
                                    {"WWWWWWWWWWWWWWWWWW",  //
                                     "WW    VR        WW",  //
                                     "WW    VR  VR    WW",  //
                                     "WW    VR  VR    WW",  //
                                     "WW        VR  GGWW",  //
                                     "WWWWWWWWWWWWWWWWWW"},
                                    200);
  const Skill goal{SkillKind::kGoToGoal, env::kGoal, -1};
  int runs = 0;
  for (const auto& [x, y, d] : EmptyPoses(level)) {
    MiniGridEnv e = WithAgent(level, x, y, d);
    INFO("from (" << x << ", " << y << ") dir " << d);
    const int fewest =
        FewestActions(e, [&](int px, int py, int) { return e.CellAt(px, py).type == env::kGoal; });
    REQUIRE(fewest > 0);
    const Run run = RunSkill(e, goal);
    REQUIRE(run.status == SkillStatus::kDone);
    CHECK(static_cast<int>(run.actions.size()) == fewest);
    CHECK(run.terminated);
    CHECK(run.reward > 0.0);
    CHECK(e.CellAt(e.AgentPos().x, e.AgentPos().y).type == env::kGoal);
    ++runs;
  }
  CHECK(runs > 20);
}

TEST_CASE("go to the goal needs a known goal and a known way to it", "[skills][act]") {
  // The goal is behind a locked door.
  const MiniGridState level = Parse(Task::kDoorKey, {"WWWWWWWWWWWWWW",  //
                                                     "WW    WW    WW",  //
                                                     "WW    LY  GGWW",  //
                                                     "WW>>  WW    WW",  //
                                                     "WWWWWWWWWWWWWW"});
  MiniGridEnv e = WithAgent(level, 1, 3, 0);
  const Skill goal{SkillKind::kGoToGoal, env::kGoal, -1};
  WorldModel world;
  world.Observe(e, false);
  // Facing east at (1, 3): the goal is behind the closed wall and door.
  CHECK_FALSE(world.Seen(4, 2));
  CHECK_FALSE(world.Seen(5, 2));
  CHECK_FALSE(goal.CanStart(e, world));
  SkillStep step = SkillAction(goal, e, world);
  CHECK(step.status == SkillStatus::kFailed);
  CHECK(step.why.find("goal") != std::string::npos);
  world.Observe(e, true);
  CHECK(goal.CanStart(e, world));
  step = SkillAction(goal, e, world);
  CHECK(step.status == SkillStatus::kFailed);
  CHECK(step.why.find("no known path") != std::string::npos);
}

TEST_CASE("explore ends as soon as a new object is in sight", "[skills][act][explore]") {
  const MiniGridState level = Parse(Task::kDoorKey, {"WWWWWWWWWWWWWWWWWW",  //
                                                     "WW              WW",  //
                                                     "WW  KY          WW",  //
                                                     "WW              WW",  //
                                                     "WW          >>  WW",  //
                                                     "WW              WW",  //
                                                     "WWWWWWWWWWWWWWWWWW"});
  for (int d = 0; d < 4; ++d) {
    MiniGridEnv e = WithAgent(level, 6, 4, d);
    WorldModel world;
    world.Observe(e, false);
    INFO("dir " << d);
    const int at_start = world.ObjectsKnown();
    if (world.Seen(2, 2)) continue;  // the key is already in view this way
    CHECK(at_start == 0);
    SkillRunner runner;
    runner.Start(kExplore, world, 100);
    int actions = 0;
    std::optional<int> first_new;
    for (;;) {
      const SkillStep step = runner.Step(e, world);
      if (step.status != SkillStatus::kRunning) {
        REQUIRE(step.status == SkillStatus::kDone);
        break;
      }
      e.Step(step.action);
      ++actions;
      world.Observe(e, false);
      if (!first_new && world.ObjectsKnown() > at_start) first_new = actions;
      REQUIRE(actions < 100);
    }
    // It stopped right after the action that brought the key into sight.
    REQUIRE(first_new.has_value());
    CHECK(actions == *first_new);
    CHECK(world.Seen(2, 2));
    CHECK(world.At(2, 2).SameEncoding(Cell{env::kKey, env::kYellow, 0, 0}));
    Skill pickup{SkillKind::kPickup, env::kKey, -1};
    CHECK(pickup.CanStart(e, world));
  }
}

// Cells reachable on foot from the agent in the true grid (empty cells and open doors).
CellSet Reachable(const MiniGridEnv& e) {
  CellSet out;
  std::vector<Pos> stack = {e.AgentPos()};
  out.insert({e.AgentPos().x, e.AgentPos().y});
  while (!stack.empty()) {
    const Pos p = stack.back();
    stack.pop_back();
    for (const Pos& f : env::kDirVec) {
      const Pos q{p.x + f.x, p.y + f.y};
      if (!e.Core().InGrid(q.x, q.y) || out.count({q.x, q.y})) continue;
      const Cell& c = e.CellAt(q.x, q.y);
      if (c.type != env::kEmpty && !(c.type == env::kDoor && c.state == env::kOpen)) continue;
      out.insert({q.x, q.y});
      stack.push_back(q);
    }
  }
  return out;
}

TEST_CASE("explore until it fails sees every cell beside the reachable region and no more",
          "[skills][act][explore]") {
  // The agent's room is shut by a locked door: the right-hand room stays unknown.
  const MiniGridState level = Parse(Task::kDoorKey, {"WWWWWWWWWWWWWWWWWW",  //
                                                     "WW      WW      WW",  //
                                                     "WW  WW  WW  KR  WW",  //
                                                     "WW      LY      WW",  //
                                                     "WW  AB  WW    GGWW",  //
                                                     "WW      WW      WW",  //
                                                     "WWWWWWWWWWWWWWWWWW"});
  for (int d = 0; d < 4; ++d) {
    MiniGridEnv e = WithAgent(level, 1, 1, d);
    WorldModel world;
    Run run;
    int rounds = 0;
    do {
      run = RunSkill(e, world, kExplore, 200, false);
      ++rounds;
      REQUIRE(rounds < 20);
    } while (run.status == SkillStatus::kDone);
    INFO("dir " << d << " after " << rounds << " rounds: " << run.why);
    CHECK(run.status == SkillStatus::kFailed);
    CHECK(run.why.find("nothing reachable") != std::string::npos);
    CHECK(world.ObjectsKnown() == 2);  // the blue ball and the locked door
    const CellSet reach = Reachable(e);
    for (const auto& [x, y] : reach) {
      for (const Pos& f : env::kDirVec) CHECK(world.Seen(x + f.x, y + f.y));
    }
    for (int y = 0; y < e.Height(); ++y) {
      for (int x = 5; x < e.Width() - 1; ++x) CHECK_FALSE(world.Seen(x, y));
    }
    CHECK(e.Carrying().type == env::kEmpty);
    CHECK(e.CellAt(4, 3).state == env::kLocked);  // explore only looks
  }
  // Knowing everything already, explore has nothing to do: it is done at once.
  MiniGridEnv e = WithAgent(level, 1, 1, 0);
  const Run run = RunSkill(e, kExplore, 200, true);
  CHECK(run.status == SkillStatus::kDone);
  CHECK(run.actions.empty());
}

TEST_CASE("a runner fails at its step cap and not a step earlier", "[skills][act]") {
  const MiniGridState room = ObjectRoom();
  const Skill go{SkillKind::kGoTo, env::kKey, env::kYellow};
  MiniGridEnv probe = WithAgent(room, 7, 5, 0);
  const int fewest = FewestToFace(probe, Is(env::kKey, env::kYellow));
  REQUIRE(fewest > 4);
  {
    MiniGridEnv e = WithAgent(room, 7, 5, 0);
    const Run run = RunSkill(e, go, fewest);  // exactly enough
    CHECK(run.status == SkillStatus::kDone);
    CHECK(static_cast<int>(run.actions.size()) == fewest);
  }
  {
    MiniGridEnv e = WithAgent(room, 7, 5, 0);
    WorldModel world;
    const Run run = RunSkill(e, world, go, fewest - 1, true);
    CHECK(run.status == SkillStatus::kFailed);
    CHECK(static_cast<int>(run.actions.size()) == fewest - 1);
    CHECK(run.why.find("'go to the yellow key' took " + std::to_string(fewest - 1) +
                       " steps without finishing") == 0);
  }
  {
    MiniGridEnv e = WithAgent(room, 7, 5, 0);
    WorldModel world;
    world.Observe(e, true);
    SkillRunner runner;
    runner.Start(go, world, 0);
    CHECK(runner.Step(e, world).status == SkillStatus::kFailed);
    CHECK(runner.Steps() == 0);
    CHECK(runner.MaxSteps() == 0);
    CHECK(runner.Current() == go);
  }
}

TEST_CASE("a restored runner goes on as the original would", "[skills][act]") {
  // Explore under partial observability: what it saw at the start decides when it ends.
  const MiniGridState level = Parse(Task::kDoorKey, {"WWWWWWWWWWWWWWWWWW",  //
                                                     "WW              WW",  //
                                                     "WW  KY          WW",  //
                                                     "WW              WW",  //
                                                     "WW          >>  WW",  //
                                                     "WW              WW",  //
                                                     "WWWWWWWWWWWWWWWWWW"});
  MiniGridEnv e = WithAgent(level, 6, 4, 0);
  WorldModel world;
  world.Observe(e, false);
  REQUIRE_FALSE(world.Seen(2, 2));
  SkillRunner a;
  a.Start(kExplore, world, 40);
  for (int i = 0; i < 1; ++i) {
    const SkillStep step = a.Step(e, world);
    REQUIRE(step.status == SkillStatus::kRunning);
    e.Step(step.action);
    world.Observe(e, false);
  }
  SkillRunner b;
  b.Restore(a.Current(), a.MaxSteps(), a.Steps(), a.ObjectsAtStart());
  CHECK(b.Current() == a.Current());
  MiniGridEnv e2 = e;
  WorldModel world2;
  world2.Load(world.Save());
  int more = 0;
  for (;;) {
    const SkillStep sa = a.Step(e, world), sb = b.Step(e2, world2);
    REQUIRE(sa.status == sb.status);
    REQUIRE(sa.action == sb.action);
    REQUIRE(a.Steps() == b.Steps());
    if (sa.status != SkillStatus::kRunning) {
      CHECK(sa.status == SkillStatus::kDone);
      break;
    }
    e.Step(sa.action);
    e2.Step(sb.action);
    world.Observe(e, false);
    world2.Observe(e2, false);
    ++more;
  }
  CHECK(more > 0);
  CHECK(world2.Seen(2, 2));
}

TEST_CASE("a skill can start only when what it needs is known or held", "[skills][act]") {
  const MiniGridState level = Parse(Task::kDoorKey, {"WWWWWWWWWWWWWWWWWW",  //
                                                     "WW      WW      WW",  //
                                                     "WW  KY  WW  AR  WW",  //
                                                     "WW      LY      WW",  //
                                                     "WW  >>  WW    GGWW",  //
                                                     "WWWWWWWWWWWWWWWWWW"});
  const Skill pickup_key{SkillKind::kPickup, env::kKey, env::kYellow};
  const Skill goto_key{SkillKind::kGoTo, env::kKey, -1};
  const Skill pickup_red_key{SkillKind::kPickup, env::kKey, env::kRed};
  const Skill goto_ball{SkillKind::kGoTo, env::kBall, env::kRed};
  const Skill open{SkillKind::kOpen, env::kDoor, -1};
  const Skill drop{SkillKind::kDrop, 0, -1};
  const Skill goal{SkillKind::kGoToGoal, env::kGoal, -1};

  WorldModel nothing;
  MiniGridEnv e = WithAgent(level, 2, 4, 1);  // facing the bottom wall
  for (const Skill& s : {pickup_key, goto_key, goto_ball, open, drop, goal}) {
    CHECK_FALSE(s.CanStart(e, nothing));
  }
  CHECK(kExplore.CanStart(e, nothing));

  WorldModel world;
  world.Observe(e, false);
  CHECK_FALSE(world.Seen(2, 2));
  CHECK_FALSE(pickup_key.CanStart(e, world));

  // Turned north, the key and the door come into view; the far room does not.
  e.Step(env::kRight);
  e.Step(env::kRight);
  world.Observe(e, false);
  REQUIRE(world.Seen(2, 2));
  REQUIRE(world.Seen(4, 3));
  REQUIRE_FALSE(world.Seen(7, 4));
  CHECK(pickup_key.CanStart(e, world));
  CHECK(goto_key.CanStart(e, world));
  CHECK_FALSE(pickup_red_key.CanStart(e, world));
  CHECK_FALSE(goto_ball.CanStart(e, world));
  CHECK_FALSE(open.CanStart(e, world));  // locked, and no key in hand
  CHECK_FALSE(goal.CanStart(e, world));
  CHECK_FALSE(drop.CanStart(e, world));

  REQUIRE(RunSkill(e, world, pickup_key, 50, false).status == SkillStatus::kDone);
  CHECK(pickup_key.CanStart(e, world));  // held
  CHECK(open.CanStart(e, world));
  CHECK(drop.CanStart(e, world));
  CHECK_FALSE(Skill({SkillKind::kOpen, env::kDoor, env::kBlue}).CanStart(e, world));

  world.Observe(e, true);
  CHECK(goal.CanStart(e, world));
  CHECK(goto_ball.CanStart(e, world));
}

// ---------------------------------------------------------------------------------------------
// Partial observability: explore when the next step cannot start yet

struct Episode {
  bool success = false;
  int actions = 0;
  std::string why;
};

// Runs `plan` under partial observability: whenever the next step cannot start, explores until
// something new is in sight, then looks again.
Episode PlayExploring(MiniGridEnv& e, const Plan& plan, int cap) {
  WorldModel world;
  world.Observe(e, false);
  Episode out;
  size_t next = 0;
  SkillRunner runner;
  bool exploring = false, started = false;
  while (!e.Done()) {
    if (!started) {
      if (next >= plan.size()) {
        out.why = "the plan ran out";
        return out;
      }
      exploring = !plan[next].CanStart(e, world);
      runner.Start(exploring ? kExplore : plan[next], world, cap);
      started = true;
    }
    const SkillStep step = runner.Step(e, world);
    if (step.status == SkillStatus::kFailed) {
      out.why = SkillText(runner.Current()) + ": " + step.why;
      return out;
    }
    if (step.status == SkillStatus::kDone) {
      if (!exploring) ++next;
      started = false;
      continue;
    }
    const env::StepResult r = e.Step(step.action);
    ++out.actions;
    world.Observe(e, false);
    if (r.terminated && r.reward > 0.0) out.success = true;
  }
  if (!out.success) out.why = "the episode ended without success";
  return out;
}

TEST_CASE("exploring until each step can start solves DoorKey under partial observability",
          "[skills][partial]") {
  const Plan plan = {{SkillKind::kPickup, env::kKey, -1},
                     {SkillKind::kOpen, env::kDoor, -1},
                     {SkillKind::kGoToGoal, env::kGoal, -1}};
  for (const int size : {5, 8, 16}) {
    int solved = 0, levels = 0;
    long actions = 0;
    for (uint64_t seed = 0; seed < 200; ++seed) {
      MiniGridEnv e = Level("doorkey", seed, size);
      const MiniGridEnv start = e;
      const Episode ep = PlayExploring(e, plan, 400);
      UNSCOPED_INFO("DoorKey-" << size << " level " << seed << ": " << ep.why);
      ++levels;
      if (ep.success) {
        ++solved;
        actions += ep.actions;
      }
      // No episode beats the level's shortest solution (a search over whole env states).
      if (size <= 8 && seed < 10) CHECK(ep.actions >= env::testing::ShortestSolution(start));
    }
    INFO("DoorKey-" << size << ": " << solved << " of " << levels << " solved, "
                    << (solved ? actions / solved : 0) << " actions on average");
    // Every DoorKey level is solvable this way: the key and the door are on the agent's side,
    // explore reaches every cell one can face, and the goal lies beyond the opened door. All 200
    // levels of each size were solved when this was written; 98% leaves room for an odd layout
    // after a generator change, not for a weak controller.
    CHECK(solved >= levels * 98 / 100);
    // And it walks purposefully: on average under 4 actions per cell of the grid's side (10,
    // 17 and 46 actions were measured for sizes 5, 8 and 16; the step limit is 10 * size^2).
    CHECK(actions < static_cast<long>(solved) * 4 * size);
  }
}

TEST_CASE("exploring until each step can start solves LavaCrossing and RedBlueDoors",
          "[skills][partial]") {
  struct Case {
    const char* name;
    Plan plan;
  };
  const std::vector<Case> cases = {
      {"lavacrossing", {{SkillKind::kGoToGoal, env::kGoal, -1}}},
      {"redbluedoors",
       {{SkillKind::kOpen, env::kDoor, env::kRed}, {SkillKind::kOpen, env::kDoor, env::kBlue}}}};
  for (const Case& c : cases) {
    int solved = 0;
    for (uint64_t seed = 0; seed < 100; ++seed) {
      MiniGridEnv e = Level(c.name, seed);
      const Episode ep = PlayExploring(e, c.plan, 400);
      UNSCOPED_INFO(c.name << " level " << seed << ": " << ep.why);
      solved += ep.success ? 1 : 0;
    }
    INFO(c.name << ": " << solved << " of 100");
    CHECK(solved >= 98);  // 100 of 100 each when written
  }
}

// ---------------------------------------------------------------------------------------------
// DescribeKnown

TEST_CASE("DescribeKnown names every kind of object seen once, in a fixed order",
          "[skills][describe]") {
  const MiniGridState level = Parse(Task::kDoorKey, {"WWWWWWWWWWWWWWWWWW",  //
                                                     "WW  KY  WW  GG  WW",  //
                                                     "WW  KY  LY      WW",  //
                                                     "WW  AR  WW  VR  WW",  //
                                                     "WW      DB  BP  WW",  //
                                                     "WW  KY  WW  KB  WW",  //
                                                     "WWWWWWWWWWWWWWWWWW"});
  MiniGridEnv e = WithAgent(level, 1, 4, 3);
  WorldModel world;
  world.Observe(e, true);
  CHECK(DescribeKnown(world, e) ==
        "Seen so far: a closed blue door; a locked yellow door; a blue key; a yellow key; a red "
        "ball; a purple box; lava; the green goal.\nCarrying: nothing.\nMission: test.");
  WorldModel none;
  CHECK(DescribeKnown(none, e) ==
        "Seen so far: nothing of note.\nCarrying: nothing.\nMission: test.");

  // Facing north from (1, 4) the view ends at the x = 4 wall: the left room and its two doors.
  WorldModel partial;
  partial.Observe(e, false);
  const std::string left =
      "Seen so far: a closed blue door; a locked yellow door; a yellow key; a red ball.\n";
  CHECK(DescribeKnown(partial, e) == left + "Carrying: nothing.\nMission: test.");

  // What lies beyond the wall does not matter, the agent's own pose does not either.
  MiniGridState other = level;
  other.At(6, 3) = env::kEmptyCell;
  other.At(7, 4) = Cell{env::kBall, env::kGreen, 0, 0};
  other.At(6, 1) = env::kEmptyCell;
  MiniGridEnv e2 = WithAgent(other, 1, 4, 3);
  WorldModel partial2;
  partial2.Observe(e2, false);
  CHECK(DescribeKnown(partial2, e2) == DescribeKnown(partial, e));
  CHECK(DescribeKnown(partial, e2) == DescribeKnown(partial, e));

  // Carrying names the object; door states follow what was seen last.
  REQUIRE(RunSkill(e, partial, {SkillKind::kPickup, env::kKey, env::kYellow}, 50, false).status ==
          SkillStatus::kDone);
  REQUIRE(RunSkill(e, partial, {SkillKind::kOpen, env::kDoor, env::kBlue}, 50, false).status ==
          SkillStatus::kDone);
  const std::string text = DescribeKnown(partial, e);
  INFO(text);
  CHECK(text.find("Seen so far: an open blue door; a locked yellow door; ") == 0);
  CHECK(text.find("; a yellow key; ") != std::string::npos);
  CHECK(text.find("; a red ball") != std::string::npos);
  CHECK(text.find("a open") == std::string::npos);
  CHECK(text.find("closed") == std::string::npos);
  CHECK(EndsWith(text, ".\nCarrying: a yellow key.\nMission: test."));
}

TEST_CASE("DescribeKnown ends with the env's mission", "[skills][describe]") {
  const MiniGridEnv e = Level("doorkey", 2, 8);
  WorldModel world;
  world.Observe(e, false);
  const std::string text = DescribeKnown(world, e);
  CHECK(EndsWith(text,
                 ".\nCarrying: nothing.\nMission: use the key to open the door and then get to "
                 "the goal."));
  CHECK(text.find("Seen so far: ") == 0);
  // The key and the door are on the agent's side but not necessarily in view; whatever is named
  // was seen.
  world.Observe(e, true);
  const std::string all = DescribeKnown(world, e);
  CHECK(all.find("a locked ") != std::string::npos);
  CHECK(all.find(" key") != std::string::npos);
  CHECK(all.find("the green goal") != std::string::npos);
}

}  // namespace
}  // namespace mira::skills
