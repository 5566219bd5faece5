// The placement and reachability rules the MiniGrid-family level generators share.
#include "mira/env/minigrid_levels.h"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <utility>

#include "mira/core/check.h"

namespace mira::env {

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
