#include "mira/env/minigrid_levels.h"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <utility>

#include "mira/core/check.h"

namespace mira::env {
namespace {

constexpr const char* kDoorKeyMission = "use the key to open the door and then get to the goal";
constexpr const char* kLavaMission = "avoid the lava and get to the green goal square";
constexpr const char* kRedBlueMission = "open the red door then the blue door";
constexpr const char* kGoToTheMission = "go to the red ball";
constexpr const char* kGoToAMission = "go to a red ball";

// Flat indices of candidate cells, filled without allocating.
struct CellList {
  std::array<int16_t, kMaxGridSide * kMaxGridSide> cells;
  int size = 0;
  void Add(int index) { cells[size++] = static_cast<int16_t>(index); }
  int Pick(core::Rng& rng) const {
    MIRA_CHECK(size > 0, "no free cell to place an object on");
    return cells[rng.UniformInt(0, size)];
  }
};

// MiniGrid's place_obj / place_agent: a uniform empty cell of the rectangle that is not the
// agent's cell (rejection sampling over the rectangle has the same distribution).
CellList FreeCells(const GridCore& g, int x0, int y0, int w, int h) {
  CellList list;
  for (int y = std::max(y0, 0); y < std::min(y0 + h, g.height); ++y) {
    for (int x = std::max(x0, 0); x < std::min(x0 + w, g.width); ++x) {
      const int idx = GridCore::Index(x, y);
      if (g.cells[idx].type == kEmpty && idx != g.agent) list.Add(idx);
    }
  }
  return list;
}

Cell MakeCell(uint8_t type, uint8_t colour, uint8_t state = 0) {
  return Cell{type, colour, state, 0};
}

int Manhattan(int a, int b) {
  return std::abs(GridCore::X(a) - GridCore::X(b)) + std::abs(GridCore::Y(a) - GridCore::Y(b));
}

}  // namespace

const char* GenerateDoorKey(GridCore& g, core::Rng& rng, int size) {
  MIRA_CHECK(size >= 5 && size <= kMaxGridSide, "DoorKey size out of range");
  g.Clear(size, size);
  g.WallRect(0, 0, size, size);
  g.At(size - 2, size - 2) = MakeCell(kGoal, kGreen);
  // The wall column splits the room; the agent and the key are left of it.
  const int split = static_cast<int>(rng.UniformInt(2, size - 2));
  for (int y = 0; y < size; ++y) g.At(split, y) = kGreyWall;
  g.agent = FreeCells(g, 0, 0, split, size).Pick(rng);
  g.dir = static_cast<int>(rng.UniformInt(0, 4));
  const int door_y = static_cast<int>(rng.UniformInt(1, size - 2));
  g.At(split, door_y) = MakeCell(kDoor, kYellow, kLocked);
  g.cells[FreeCells(g, 0, 0, split, size).Pick(rng)] = MakeCell(kKey, kYellow);
  return kDoorKeyMission;
}

const char* GenerateLavaCrossing(GridCore& g, core::Rng& rng, int size, int rivers) {
  MIRA_CHECK(size % 2 == 1 && size >= 5 && size <= kMaxGridSide, "LavaCrossing size must be odd");
  g.Clear(size, size);
  g.WallRect(0, 0, size, size);
  g.agent = GridCore::Index(1, 1);
  g.dir = 0;
  g.At(size - 2, size - 2) = MakeCell(kGoal, kGreen);

  // Candidate rivers: vertical ones at x = 2, 4, ..., size-3, then horizontal ones at the same
  // ys; shuffle and keep the first `rivers`.
  struct River {
    bool vertical;
    int at;
  };
  std::array<River, kMaxGridSide> candidates{};
  int num_candidates = 0;
  for (int i = 2; i < size - 2; i += 2) candidates[num_candidates++] = {true, i};
  for (int j = 2; j < size - 2; j += 2) candidates[num_candidates++] = {false, j};
  MIRA_CHECK(rivers >= 1 && rivers <= num_candidates, "LavaCrossing rivers out of range");
  for (int i = num_candidates - 1; i > 0; --i) {
    std::swap(candidates[i], candidates[rng.UniformInt(0, i + 1)]);
  }
  // limits_x: 0, the vertical rivers' xs sorted, size-1 (sub-room boundaries); same for y.
  std::array<int, kMaxGridSide> limits_x{};
  std::array<int, kMaxGridSide> limits_y{};
  int num_vertical = 0;
  int num_horizontal = 0;
  limits_x[0] = limits_y[0] = 0;
  for (int k = 0; k < rivers; ++k) {
    if (candidates[k].vertical) {
      limits_x[1 + num_vertical++] = candidates[k].at;
    } else {
      limits_y[1 + num_horizontal++] = candidates[k].at;
    }
  }
  std::sort(limits_x.begin() + 1, limits_x.begin() + 1 + num_vertical);
  std::sort(limits_y.begin() + 1, limits_y.begin() + 1 + num_horizontal);
  limits_x[1 + num_vertical] = size - 1;
  limits_y[1 + num_horizontal] = size - 1;
  for (int k = 1; k <= num_vertical; ++k) {
    for (int y = 1; y < size - 1; ++y) g.At(limits_x[k], y) = MakeCell(kLava, kRed);
  }
  for (int k = 1; k <= num_horizontal; ++k) {
    for (int x = 1; x < size - 1; ++x) g.At(x, limits_y[k]) = MakeCell(kLava, kRed);
  }

  // A random monotone route through the sub-rooms: one move across each river, in shuffled
  // order; each crossing clears one lava cell strictly inside the current sub-room's span.
  std::array<bool, kMaxGridSide> cross_vertical{};
  int num_moves = 0;
  for (int k = 0; k < num_vertical; ++k) cross_vertical[num_moves++] = true;
  for (int k = 0; k < num_horizontal; ++k) cross_vertical[num_moves++] = false;
  for (int i = num_moves - 1; i > 0; --i) {
    std::swap(cross_vertical[i], cross_vertical[rng.UniformInt(0, i + 1)]);
  }
  int room_x = 0;
  int room_y = 0;
  for (int m = 0; m < num_moves; ++m) {
    if (cross_vertical[m]) {
      const int x = limits_x[room_x + 1];
      const int y = static_cast<int>(rng.UniformInt(limits_y[room_y] + 1, limits_y[room_y + 1]));
      g.At(x, y) = kEmptyCell;
      ++room_x;
    } else {
      const int x = static_cast<int>(rng.UniformInt(limits_x[room_x] + 1, limits_x[room_x + 1]));
      const int y = limits_y[room_y + 1];
      g.At(x, y) = kEmptyCell;
      ++room_y;
    }
  }
  return kLavaMission;
}

const char* GenerateRedBlueDoors(GridCore& g, core::Rng& rng, int size) {
  MIRA_CHECK(size >= 4 && 2 * size <= kMaxGridSide, "RedBlueDoors size out of range");
  g.Clear(2 * size, size);
  g.WallRect(0, 0, 2 * size, size);
  const int left = size / 2;
  g.WallRect(left, 0, size, size);
  g.agent = FreeCells(g, left, 0, size, size).Pick(rng);
  g.dir = static_cast<int>(rng.UniformInt(0, 4));
  const int red_y = static_cast<int>(rng.UniformInt(1, size - 1));
  g.At(left, red_y) = MakeCell(kDoor, kRed, kClosed);
  const int blue_y = static_cast<int>(rng.UniformInt(1, size - 1));
  g.At(left + size - 1, blue_y) = MakeCell(kDoor, kBlue, kClosed);
  g.red_door = GridCore::Index(left, red_y);
  g.blue_door = GridCore::Index(left + size - 1, blue_y);
  return kRedBlueMission;
}

const char* GenerateGoToRedBall(GridCore& g, core::Rng& rng, int num_dists, bool grey) {
  constexpr int kRoom = 8;
  static constexpr uint8_t kDistractorTypes[3] = {kKey, kBall, kBox};
  while (true) {
    g.Clear(kRoom, kRoom);
    g.WallRect(0, 0, kRoom, kRoom);
    g.agent = FreeCells(g, 0, 0, kRoom, kRoom).Pick(rng);
    g.dir = static_cast<int>(rng.UniformInt(0, 4));
    // BabyAI's place_in_room: a free cell at Manhattan distance >= 2 from the agent.
    auto place = [&](Cell c) {
      CellList list;
      const CellList free = FreeCells(g, 0, 0, kRoom, kRoom);
      for (int i = 0; i < free.size; ++i) {
        if (Manhattan(free.cells[i], g.agent) >= 2) list.Add(free.cells[i]);
      }
      g.cells[list.Pick(rng)] = c;
    };
    place(MakeCell(kBall, kRed));
    for (int d = 0; d < num_dists; ++d) {
      const auto colour = static_cast<uint8_t>(rng.UniformInt(0, kNumColours));
      const uint8_t type = kDistractorTypes[rng.UniformInt(0, 3)];
      place(MakeCell(type, grey ? static_cast<uint8_t>(kGrey) : colour));
    }
    if (!AllObjectsReachable(g)) continue;  // BabyAI regenerates the whole layout
    const int red_balls = TagRedBallTargets(g);
    return red_balls > 1 ? kGoToAMission : kGoToTheMission;
  }
}

bool AllObjectsReachable(const GridCore& g) {
  std::array<bool, kGridCells> reached{};
  std::array<int16_t, kGridCells> stack;
  int top = 0;
  stack[top++] = static_cast<int16_t>(g.agent);
  reached[g.agent] = true;
  while (top > 0) {
    const int idx = stack[--top];
    const Cell& c = g.cells[idx];
    // Something other than a door blocks the fill (the agent's own cell never does).
    if (idx != g.agent && c.type != kEmpty && c.type != kDoor) continue;
    for (int d = 0; d < 4; ++d) {
      const int next = idx + kDirStep[d];
      const int nx = GridCore::X(next);
      const int ny = GridCore::Y(next);
      if (!g.InGrid(nx, ny) || reached[next]) continue;
      reached[next] = true;
      stack[top++] = static_cast<int16_t>(next);
    }
  }
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      const int idx = GridCore::Index(x, y);
      const uint8_t type = g.cells[idx].type;
      if (type != kEmpty && type != kWall && !reached[idx]) return false;
    }
  }
  return true;
}

int TagRedBallTargets(GridCore& g) {
  g.num_targets = 0;
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      const int idx = GridCore::Index(x, y);
      Cell& c = g.cells[idx];
      c.tag = 0;
      if (c.type == kBall && c.colour == kRed && g.num_targets < kMaxTargets) {
        c.tag = static_cast<uint8_t>(g.num_targets + 1);
        g.target_pos[g.num_targets] = idx;
        g.tracked_pos[g.num_targets] = idx;
        ++g.num_targets;
      }
    }
  }
  return g.num_targets;
}

}  // namespace mira::env
