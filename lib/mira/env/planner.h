// Shortest plans over the env's own subgoal plan: what an accurate teacher would suggest.
// Used by `mira graph oracle` (prior graphs for experiments and tests) and the simulated teacher.
#pragma once

#include <vector>

#include "mira/env/env.h"
#include "mira/env/subgoal.h"

namespace mira::env {

// Actions that complete the current subgoal of `env` along a shortest path: forward steps and
// turns descending the subgoal's DistanceField (ties: forward, then left, then right; FrozenLake:
// the intended move, slips ignored), then the pickup, toggle or drop (facing an empty cell) the
// subgoal needs. Empty
// when the subgoal cannot be reached.
std::vector<int> PlanSubgoal(const Env& env);

// One step of a played plan: the state the action was taken in and the subgoal it served.
struct PlannedStep {
  SymbolicState state;
  Subgoal subgoal;
  int action = 0;
};

// Plays PlanSubgoal on a copy of `env` subgoal after subgoal until the episode ends or
// `max_steps` actions were taken. Slippery FrozenLake replans from wherever a slip lands.
std::vector<PlannedStep> PlayPlan(const Env& env, int max_steps);

}  // namespace mira::env
