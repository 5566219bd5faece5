// MiniGrid-LavaCrossingS{9N1..}: its declaration and its level generator.
#include <algorithm>
#include <array>
#include <string>
#include <utility>

#include "mira/core/check.h"
#include "mira/env/declarations.h"
#include "mira/env/minigrid_levels.h"

namespace mira::env {
namespace {

constexpr const char* kLavaMission = "avoid the lava and get to the green goal square";

// Lava river candidates of a LavaCrossing grid (vertical plus horizontal).
int MaxRivers(int size) { return 2 * ((size - 3) / 2); }

}  // namespace

EnvDescription LavaCrossingDescription() {
  EnvDescription d = MiniGridDescription();
  d.name = "lavacrossing";
  d.reference = "MiniGrid-LavaCrossingS{9N1,9N2,9N3,11N5}-v0";
  d.summary = "cross lava rivers through their single gaps to the goal";
  d.params = {
      {"size", "9", "9 or 11", "grid side S"},
      {"rivers", "1 (size 9), 5 (size 11)", "1..6 for size 9, 1..8 for size 11",
       "number of lava rivers N"},
      {"max_steps", "0", ">= 0", "step limit, also the reward scale; 0 = 4 * size^2 (S9: 324)"}};
  d.resolve = [](EnvParams& p) {
    if (p.size == 0) p.size = 9;
    if (p.size != 9 && p.size != 11) SizeError(p, "9 or 11");
    if (p.rivers == 0) p.rivers = p.size == 9 ? 1 : 5;
    if (p.rivers < 1 || p.rivers > MaxRivers(p.size)) {
      ParamFail("rivers", "lavacrossing rivers must be between 1 and " +
                              std::to_string(MaxRivers(p.size)) + " for size " +
                              std::to_string(p.size) + ", got " + std::to_string(p.rivers));
    }
    if (p.max_steps == 0) p.max_steps = 4 * p.size * p.size;
  };
  return d;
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

}  // namespace mira::env
