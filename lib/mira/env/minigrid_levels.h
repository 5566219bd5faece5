// Level generators of the MiniGrid-family envs. They follow the rules and distributions of
// MiniGrid 3.1 / BabyAI (spec section 7) with our own RNG; numpy's streams are not reproduced.
#pragma once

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

// BabyAI's check_objs_reachable: flood fill from the agent over empty cells and doors; every
// non-wall object must be in or next to the filled region.
bool AllObjectsReachable(const GridCore& g);

// Makes every red ball in the grid a GoTo target (tags, tracked and verifier positions) and
// returns how many there are.
int TagRedBallTargets(GridCore& g);

}  // namespace mira::env
