// MiniGrid-DoorKey-NxN: its declaration and its level generator.
#include <algorithm>

#include "mira/core/check.h"
#include "mira/env/declarations.h"
#include "mira/env/minigrid_levels.h"

namespace mira::env {
namespace {
constexpr const char* kDoorKeyMission = "use the key to open the door and then get to the goal";
}  // namespace

EnvDescription DoorKeyDescription() {
  EnvDescription d = MiniGridDescription();
  d.name = "doorkey";
  d.reference = "MiniGrid-DoorKey-{5x5,6x6,8x8,16x16}-v0";
  d.summary = "pick up the key, unlock the door, reach the goal";
  d.params = {
      {"size", "8", "5, 6, 8 or 16", "grid side N"},
      {"max_steps", "0", ">= 0", "step limit, also the reward scale; 0 = 10 * size^2 (8x8: 640)"}};
  d.resolve = [](EnvParams& p) {
    if (p.size == 0) p.size = 8;
    if (p.size != 5 && p.size != 6 && p.size != 8 && p.size != 16) SizeError(p, "5, 6, 8 or 16");
    if (p.max_steps == 0) p.max_steps = 10 * p.size * p.size;
  };
  return d;
}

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

}  // namespace mira::env
