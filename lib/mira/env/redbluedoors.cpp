// MiniGrid-RedBlueDoors-{6x6,8x8}: its declaration and its level generator (the red-then-blue
// rule itself is in the engine's step, minigrid.cpp).
#include "mira/core/check.h"
#include "mira/env/declarations.h"
#include "mira/env/minigrid_levels.h"

namespace mira::env {
namespace {
constexpr const char* kRedBlueMission = "open the red door then the blue door";
}  // namespace

EnvDescription RedBlueDoorsDescription() {
  EnvDescription d = MiniGridDescription();
  d.name = "redbluedoors";
  d.reference = "MiniGrid-RedBlueDoors-{6x6,8x8}-v0";
  d.summary = "open the red door, then the blue door";
  d.params = {
      {"size", "6", "6 or 8", "inner room side (grid is 2*size x size)"},
      {"max_steps", "0", ">= 0", "step limit, also the reward scale; 0 = 20 * size^2 (6x6: 720)"}};
  d.resolve = [](EnvParams& p) {
    if (p.size == 0) p.size = 6;
    if (p.size != 6 && p.size != 8) SizeError(p, "6 or 8");
    if (p.max_steps == 0) p.max_steps = 20 * p.size * p.size;
  };
  return d;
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

}  // namespace mira::env
