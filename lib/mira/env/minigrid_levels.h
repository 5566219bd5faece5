// What the level generators of the MiniGrid-family envs share. The generators themselves live in
// each env's file (doorkey.cpp, lavacrossing.cpp, redbluedoors.cpp, redball.cpp,
// distracted_doorkey.cpp) with its declaration; they follow the rules and distributions of
// MiniGrid 3.1 / BabyAI (spec section 7) with our own RNG; numpy's streams are not reproduced.
#pragma once

#include <array>
#include <cstdint>
#include <cstdlib>

#include "mira/core/check.h"
#include "mira/core/rng.h"
#include "mira/env/minigrid.h"

namespace mira::env {

// MiniGrid-DoorKey-NxN; returns the mission.
const char* GenerateDoorKey(GridCore& g, core::Rng& rng, int size);
// MiniGrid-LavaCrossingS{size}N{rivers}; returns the mission.
const char* GenerateLavaCrossing(GridCore& g, core::Rng& rng, int size, int rivers);
// MiniGrid-RedBlueDoors-{size}x{size}; returns the mission.
const char* GenerateRedBlueDoors(GridCore& g, core::Rng& rng, int size);
// BabyAI-GoToRedBall (num_dists 7), -Grey (grey), -NoDists (num_dists 0); returns the mission.
const char* GenerateGoToRedBall(GridCore& g, core::Rng& rng, int num_dists, bool grey);
// Our Distracted DoorKey (defined in distracted_doorkey.cpp); returns the mission.
const char* GenerateDistractedDoorKey(GridCore& g, core::Rng& rng, int size, int num_distractors);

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
CellList FreeCells(const GridCore& g, int x0, int y0, int w, int h);

inline Cell MakeCell(uint8_t type, uint8_t colour, uint8_t state = 0) {
  return Cell{type, colour, state, 0};
}

// Manhattan distance between two flat indices.
inline int Manhattan(int a, int b) {
  return std::abs(GridCore::X(a) - GridCore::X(b)) + std::abs(GridCore::Y(a) - GridCore::Y(b));
}

// BabyAI's check_objs_reachable: flood fill from the agent over empty cells and doors; every
// non-wall object must be in or next to the filled region.
bool AllObjectsReachable(const GridCore& g);

// Makes every red ball in the grid a GoTo target (tags, tracked and verifier positions) and
// returns how many there are.
int TagRedBallTargets(GridCore& g);

}  // namespace mira::env
