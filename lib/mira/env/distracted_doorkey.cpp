// Distracted DoorKey: mira's own env (the paper's "DoorKey with BabyAI-style distractors";
// MiniGrid has no such env). Exact definition, for size N (6, 8 or 16; default 8) and
// D = num_distractors (0 .. (N-2)^2 / 4; default 4):
//
//  1. The base layout is a DoorKey-N level drawn exactly as GenerateDoorKey does: wall column
//     x = s (s uniform in 2..N-3), goal at (N-2, N-2), agent and yellow key left of the wall,
//     yellow locked door at (s, d) with d uniform in 1..N-3.
//  2. D distractors are added one after the other. Each is a ball or a box (uniform) of a
//     colour drawn uniformly from red, green, blue, purple and grey: never yellow, so no
//     distractor looks like the key or the door, and there is no second key. Each goes on a
//     uniformly random empty interior cell on either side of the wall, excluding the cells at
//     Manhattan distance < 2 from the agent (BabyAI's place_in_room rule) and the two cells
//     directly in front of the door, (s-1, d) and (s+1, d). The goal is never empty, so it is
//     never covered.
//  3. Reachability (BabyAI's "no unblocking" rule, made door-aware): a flood fill from the
//     agent over empty cells and the key's cell (the key is taken first anyway) must reach the
//     key and the cell in front of the door, and every object left of the wall must be in or
//     next to it; a flood fill from (s+1, d) over empty cells must have the goal and every
//     object right of the wall in or next to it. On failure the distractors are removed and
//     step 2 is redrawn (the base layout is kept); after 100 failed draws the whole level is
//     redrawn from step 1.
//
// Dynamics, mission ("use the key to open the door and then get to the goal"), reward and the
// default max_steps (10 N^2) are DoorKey's. Distractors can be picked up, dropped and (boxes)
// toggled away like any MiniGrid object.
#include <array>
#include <cstdlib>
#include <string>

#include "mira/core/check.h"
#include "mira/env/declarations.h"
#include "mira/env/minigrid_levels.h"

namespace mira::env {
namespace {

constexpr uint8_t kDistractorColours[5] = {kRed, kGreen, kBlue, kPurple, kGrey};
constexpr int kPlacementTries = 100;

// The largest distractor count: a quarter of the interior cells, so a valid placement is always
// found quickly.
int MaxDistractors(int size) { return (size - 2) * (size - 2) / 4; }

// Flood fill from `start` over empty cells (and the cell `also`); marks the filled region.
void Fill(const GridCore& g, int start, int also, std::array<bool, kGridCells>& region) {
  std::array<int16_t, kGridCells> stack;
  int top = 0;
  region[start] = true;
  stack[top++] = static_cast<int16_t>(start);
  while (top > 0) {
    const int idx = stack[--top];
    for (int d = 0; d < 4; ++d) {
      const int next = idx + kDirStep[d];
      if (region[next]) continue;
      if (g.cells[next].type != kEmpty && next != also) continue;
      region[next] = true;
      stack[top++] = static_cast<int16_t>(next);
    }
  }
}

// In the region or next to it.
bool Touches(const std::array<bool, kGridCells>& region, int idx) {
  if (region[idx]) return true;
  for (int d = 0; d < 4; ++d) {
    if (region[idx + kDirStep[d]]) return true;
  }
  return false;
}

bool Reachable(const GridCore& g, int split, int door_y, int key) {
  std::array<bool, kGridCells> left{};
  std::array<bool, kGridCells> right{};
  Fill(g, g.agent, key, left);
  Fill(g, GridCore::Index(split + 1, door_y), kNoPos, right);
  if (!left[key] || !left[GridCore::Index(split - 1, door_y)]) return false;
  for (int y = 1; y < g.height - 1; ++y) {
    for (int x = 1; x < g.width - 1; ++x) {
      const int idx = GridCore::Index(x, y);
      const uint8_t type = g.cells[idx].type;
      if (type == kEmpty || type == kWall || type == kDoor) continue;
      if (!Touches(x < split ? left : right, idx)) return false;
    }
  }
  return true;
}

}  // namespace

EnvDescription DistractedDoorKeyDescription() {
  EnvDescription d = MiniGridDescription();
  d.name = "distracted_doorkey";
  d.reference = "mira";
  d.summary = "DoorKey with ball and box distractors (definition in distracted_doorkey.cpp)";
  d.params = {
      {"size", "8", "6, 8 or 16", "grid side N"},
      {"num_distractors", "4", "0..(size-2)^2/4 (size 8: 0..9)", "balls and boxes added"},
      {"max_steps", "0", ">= 0", "step limit, also the reward scale; 0 = 10 * size^2 (8: 640)"}};
  d.resolve = [](EnvParams& p) {
    if (p.size == 0) p.size = 8;
    if (p.size != 6 && p.size != 8 && p.size != 16) SizeError(p, "6, 8 or 16");
    if (p.num_distractors == -1) p.num_distractors = 4;
    if (p.num_distractors < 0 || p.num_distractors > MaxDistractors(p.size)) {
      ParamFail("num_distractors", "distracted_doorkey num_distractors must be between 0 and " +
                                       std::to_string(MaxDistractors(p.size)) + " for size " +
                                       std::to_string(p.size) + ", got " +
                                       std::to_string(p.num_distractors));
    }
    if (p.max_steps == 0) p.max_steps = 10 * p.size * p.size;
  };
  return d;
}

const char* GenerateDistractedDoorKey(GridCore& g, core::Rng& rng, int size, int num_distractors) {
  MIRA_CHECK(num_distractors >= 0, "negative distractor count");
  while (true) {
    const char* mission = GenerateDoorKey(g, rng, size);
    // Recover the base layout's split, door row and key.
    int split = 0;
    int door_y = 0;
    int key = kNoPos;
    for (int y = 1; y < size - 1; ++y) {
      for (int x = 1; x < size - 1; ++x) {
        const Cell& c = g.At(x, y);
        if (c.type == kDoor) {
          split = x;
          door_y = y;
        }
        if (c.type == kKey) key = GridCore::Index(x, y);
      }
    }
    MIRA_CHECK(split > 0 && key != kNoPos, "DoorKey base layout without door or key");
    const int front_left = GridCore::Index(split - 1, door_y);
    const int front_right = GridCore::Index(split + 1, door_y);

    for (int attempt = 0; attempt < kPlacementTries; ++attempt) {
      std::array<int16_t, kMaxGridSide * kMaxGridSide> placed;
      int num_placed = 0;
      bool ok = true;
      for (int k = 0; k < num_distractors && ok; ++k) {
        const uint8_t type = rng.UniformInt(0, 2) == 0 ? kBall : kBox;
        const uint8_t colour = kDistractorColours[rng.UniformInt(0, 5)];
        std::array<int16_t, kMaxGridSide * kMaxGridSide> free;
        int num_free = 0;
        for (int y = 1; y < size - 1; ++y) {
          for (int x = 1; x < size - 1; ++x) {
            const int idx = GridCore::Index(x, y);
            if (g.cells[idx].type != kEmpty || idx == front_left || idx == front_right) continue;
            const int dist =
                std::abs(x - GridCore::X(g.agent)) + std::abs(y - GridCore::Y(g.agent));
            if (dist < 2) continue;
            free[num_free++] = static_cast<int16_t>(idx);
          }
        }
        if (num_free == 0) {
          ok = false;
          break;
        }
        const int idx = free[rng.UniformInt(0, num_free)];
        g.cells[idx] = Cell{type, colour, 0, 0};
        placed[num_placed++] = static_cast<int16_t>(idx);
      }
      if (ok && Reachable(g, split, door_y, key)) return mission;
      for (int k = 0; k < num_placed; ++k) g.cells[placed[k]] = kEmptyCell;
    }
  }
}

}  // namespace mira::env
