#include "mira/env/text.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <vector>

#include "mira/core/check.h"
#include "mira/env/frozenlake.h"
#include "mira/env/minigrid.h"

namespace mira::env {
namespace {

constexpr const char* kDirWord[4] = {"east", "south", "west", "north"};

// "a yellow key", "a locked yellow door", "the green goal", "lava".
std::string ObjectPhrase(const Cell& c) {
  switch (c.type) {
    case kDoor: {
      const char* state = c.state == kOpen ? "open" : c.state == kLocked ? "locked" : "closed";
      return fmt::format("{} {} {} door", c.state == kOpen ? "an" : "a", state,
                         ColourName(c.colour));
    }
    case kGoal: return "the green goal";
    case kLava: return "lava";
    case kWall: return "a wall";
    case kFloor: return fmt::format("a {} floor tile", ColourName(c.colour));
    default: return fmt::format("a {} {}", ColourName(c.colour), TypeName(c.type));
  }
}

std::string Carried(const Cell& c) {
  return c.type == kEmpty ? "nothing"
                          : fmt::format("a {} {}", ColourName(c.colour), TypeName(c.type));
}

// Cells of one kind as runs: "column 3, rows 1-6", "row 4, columns 1-3", "(5, 2)".
std::string Runs(const GridCore& g, bool (*match)(const Cell&), bool interior_only) {
  const int w = g.width;
  const int h = g.height;
  std::vector<bool> todo(static_cast<size_t>(w) * h, false);
  auto at = [&](int x, int y) { return todo[static_cast<size_t>(y) * w + x]; };
  auto clear = [&](int x, int y) { todo[static_cast<size_t>(y) * w + x] = false; };
  const int lo = interior_only ? 1 : 0;
  for (int y = lo; y < h - lo; ++y) {
    for (int x = lo; x < w - lo; ++x) todo[static_cast<size_t>(y) * w + x] = match(g.At(x, y));
  }
  std::vector<std::string> parts;
  for (int x = lo; x < w - lo; ++x) {  // vertical runs of 2 or more first
    for (int y = lo; y < h - lo;) {
      int end = y;
      while (end < h - lo && at(x, end)) ++end;
      if (end - y >= 2) {
        parts.push_back(fmt::format("column {}, rows {}-{}", x, y, end - 1));
        for (int k = y; k < end; ++k) clear(x, k);
      }
      y = std::max(end, y + 1);
    }
  }
  for (int y = lo; y < h - lo; ++y) {  // then horizontal runs
    for (int x = lo; x < w - lo;) {
      int end = x;
      while (end < w - lo && at(end, y)) ++end;
      if (end - x >= 2) {
        parts.push_back(fmt::format("row {}, columns {}-{}", y, x, end - 1));
        for (int k = x; k < end; ++k) clear(k, y);
      }
      x = std::max(end, x + 1);
    }
  }
  for (int y = lo; y < h - lo; ++y) {
    for (int x = lo; x < w - lo; ++x) {
      if (at(x, y)) parts.push_back(fmt::format("({}, {})", x, y));
    }
  }
  return fmt::format("{}", fmt::join(parts, "; "));
}

bool IsWall(const Cell& c) { return c.type == kWall; }
bool IsLava(const Cell& c) { return c.type == kLava; }

std::string DescribeGrid(const MiniGridEnv& env) {
  const GridCore& g = env.Core();
  std::string text = fmt::format("Mission: {}.\n", env.Mission());
  text += fmt::format(
      "The grid has {} columns and {} rows; a cell is (x, y) with x the column from the left and "
      "y the row from the top, both from 0; east is +x and south is +y. The outer border is "
      "wall.\n",
      g.width, g.height);
  const std::string walls = Runs(g, IsWall, true);
  if (!walls.empty()) text += fmt::format("Inner walls: {}.\n", walls);
  const std::string lava = Runs(g, IsLava, true);
  if (!lava.empty()) text += fmt::format("Lava (deadly): {}.\n", lava);
  std::vector<std::string> objects;
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      const Cell& c = g.At(x, y);
      if (c.type == kEmpty || c.type == kWall || c.type == kLava) continue;
      objects.push_back(fmt::format("{} at ({}, {})", ObjectPhrase(c), x, y));
    }
  }
  if (!objects.empty()) text += fmt::format("Objects: {}.\n", fmt::join(objects, "; "));
  const Pos a = env.AgentPos();
  text += fmt::format("The agent is at ({}, {}), facing {}, carrying {}.\n", a.x, a.y,
                      kDirWord[g.dir], Carried(g.carrying));
  return text;
}

std::string DescribeLake(const FrozenLakeEnv& env) {
  const int side = env.Side();
  std::string text = fmt::format(
      "FrozenLake, {0} x {0}: S start, F frozen (safe), H hole (the episode ends), G goal. "
      "Rows from the top, columns from the left, both from 0; state = row * {0} + column.\n"
      "Map:\n",
      side);
  const auto map = FrozenLakeMap(side);
  for (int r = 0; r < side; ++r) text += fmt::format("  {}\n", map[r]);
  std::vector<std::string> holes;
  for (int s = 0; s < env.NumStates(); ++s) {
    if (env.Letter(s) == 'H')
      holes.push_back(fmt::format("{} (row {}, column {})", s, s / side, s % side));
  }
  text += fmt::format("Holes at states: {}.\nStart: state 0. Goal: state {}.\n",
                      fmt::join(holes, ", "), env.NumStates() - 1);
  text += "Actions: 0 left, 1 down, 2 right, 3 up; a move off the map stays in place.\n";
  text += fmt::format("The agent is at state {} (row {}, column {}).\n", env.State(),
                      env.State() / side, env.State() % side);
  return text;
}

// "2 steps ahead and 1 to the left", "1 step to the right", "3 steps ahead".
std::string Offset(int ahead, int right) {
  const char* side = right > 0 ? "right" : "left";
  const int across = std::abs(right);
  if (ahead == 0) return fmt::format("{} step{} to the {}", across, across == 1 ? "" : "s", side);
  if (right == 0) return fmt::format("{} step{} ahead", ahead, ahead == 1 ? "" : "s");
  return fmt::format("{} step{} ahead and {} to the {}", ahead, ahead == 1 ? "" : "s", across,
                     side);
}

std::string DescribeGridView(const MiniGridEnv& env) {
  std::array<uint8_t, kSymbolicObsSize> obs;
  env.WriteSymbolicObs(obs.data());
  auto cell = [&](int vx, int vy) {
    const uint8_t* p = obs.data() + 3 * (vx * kViewSize + vy);
    return Cell{p[0], p[1], p[2], 0};
  };
  const GridCore& g = env.Core();
  std::string text =
      fmt::format("You face {} and carry {}.\n", kDirWord[g.dir], Carried(g.carrying));
  const Cell front = cell(3, 5);
  text += fmt::format("Directly ahead: {}.\n",
                      front.type == kEmpty ? std::string("an empty cell") : ObjectPhrase(front));
  std::vector<std::string> seen;
  for (int ahead = 0; ahead < kViewSize; ++ahead) {
    for (int right = -3; right <= 3; ++right) {
      if (ahead == 0 && right == 0) continue;
      const Cell c = cell(3 + right, 6 - ahead);
      if (c.type == kUnseen || c.type == kEmpty || c.type == kWall) continue;
      seen.push_back(fmt::format("{} {}", ObjectPhrase(c), Offset(ahead, right)));
    }
  }
  if (seen.empty()) {
    text += "You see no objects.\n";
  } else {
    text += fmt::format("You see: {}.\n", fmt::join(seen, "; "));
  }
  // Walls: next to the agent, and where the view straight ahead ends.
  std::vector<std::string> walls;
  if (cell(2, 6).type == kWall) walls.emplace_back("directly to the left");
  if (cell(4, 6).type == kWall) walls.emplace_back("directly to the right");
  for (int ahead = 1; ahead < kViewSize; ++ahead) {
    const Cell c = cell(3, 6 - ahead);
    if (c.type == kWall) {
      walls.push_back(fmt::format("{} step{} ahead", ahead, ahead == 1 ? "" : "s"));
      break;
    }
    if (c.type == kUnseen || c.type == kDoor) break;
  }
  if (!walls.empty()) text += fmt::format("Walls: {}.\n", fmt::join(walls, "; "));
  return text;
}

std::string DescribeLakeView(const FrozenLakeEnv& env) {
  const int side = env.Side();
  const int s = env.State();
  const int r = s / side;
  const int c = s % side;
  auto tile = [&](char letter) {
    switch (letter) {
      case 'H': return "a hole";
      case 'G': return "the goal";
      case 'S': return "the start";
      default: return "frozen ice";
    }
  };
  std::string text = fmt::format("You are at state {} (row {}, column {}), on {}.\n", s, r, c,
                                 tile(env.Letter(s)));
  constexpr const char* kNames[4] = {"Left", "Down", "Right", "Up"};
  constexpr int kDr[4] = {0, 1, 0, -1};
  constexpr int kDc[4] = {-1, 0, 1, 0};
  for (int a = 0; a < 4; ++a) {
    const int nr = r + kDr[a];
    const int nc = c + kDc[a];
    if (nr < 0 || nc < 0 || nr >= side || nc >= side) {
      text += fmt::format("{}: the edge of the map.\n", kNames[a]);
    } else {
      text += fmt::format("{}: {} (state {}).\n", kNames[a], tile(env.Letter(nr * side + nc)),
                          nr * side + nc);
    }
  }
  return text;
}

}  // namespace

std::string DescribeLevel(const Env& env) {
  if (const auto* grid = dynamic_cast<const MiniGridEnv*>(&env)) return DescribeGrid(*grid);
  if (const auto* lake = dynamic_cast<const FrozenLakeEnv*>(&env)) return DescribeLake(*lake);
  MIRA_CHECK(false, "DescribeLevel: unknown env type");
}

std::string DescribeView(const Env& env) {
  if (const auto* grid = dynamic_cast<const MiniGridEnv*>(&env)) return DescribeGridView(*grid);
  if (const auto* lake = dynamic_cast<const FrozenLakeEnv*>(&env)) return DescribeLakeView(*lake);
  MIRA_CHECK(false, "DescribeView: unknown env type");
}

}  // namespace mira::env
