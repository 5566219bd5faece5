// The subgoal phase of a state (entity + action phase, the tokens goal alignment compares) and
// shortest-path distances to a phase's target, for every env.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mira/env/env.h"
#include "mira/env/minigrid.h"

namespace mira::env {

// What a subgoal is about.
enum class Entity : uint8_t { kNone, kKey, kDoor, kGoal, kBall, kBox, kLava, kHole };
// What the agent does to it: go next to it, pick it up, drop it, toggle it, reach it (the
// episode's final target), or avoid it.
enum class Phase : uint8_t { kNavigate, kPickup, kDrop, kToggle, kReach, kAvoid };

// The subgoal the task's fixed plan assigns to the current state.
//  DoorKey / Distracted DoorKey: 0 go to the key, 1 pick up the key, 2 go to the door, 3 open
//    the door, 4 go to the goal (stage 0 is "drop the <object>" while holding a distractor
//    that keeps the key from being picked up; a closed unlocked door needs stages 2-3 again).
//  RedBlueDoors: 0 go to the red door, 1 open it, 2 go to the blue door, 3 open it.
//  LavaCrossing: 0 reach the goal. GoToRedBall: 0 reach (face) the red ball.
//  FrozenLake: 0 reach the goal.
struct Subgoal {
  int stage = 0;  // position in the task's plan; it only grows as the plan advances
  Entity entity = Entity::kNone;
  int colour = -1;  // MiniGrid colour code when the subgoal names one, else -1
  Phase phase = Phase::kNavigate;
  Pos target{-1, -1};  // the entity's cell ({-1,-1} when it has none, e.g. drop)
  bool face = true;    // done when facing `target` (objects, doors) rather than on it

  bool operator==(const Subgoal&) const = default;
};

// "key", "door", ... ("none" for kNone).
const char* EntityName(Entity e);
// "navigate", "pickup", "drop", "toggle", "reach", "avoid".
const char* PhaseName(Phase p);

// The current subgoal of `env` (a MiniGridEnv or a FrozenLakeEnv). Allocates nothing.
Subgoal CurrentSubgoal(const Env& env);
// The last subgoal of the task's plan, the one whose completion ends the episode with success
// (reach the goal; reach the red ball; open the blue door). Its stage is the plan's last.
Subgoal FinalSubgoal(const Env& env);
// The plan's subgoal for a MiniGrid state.
Subgoal MiniGridSubgoal(const GridCore& g);

// The subgoal in words: "go to the key", "open the red door", "reach the goal".
std::string SubgoalText(const Subgoal& s);
// Its tokens for goal alignment: entity, colour when named, phase ("door", "red", "toggle").
std::vector<std::string> SubgoalTokens(const Subgoal& s);

// Shortest numbers of actions (left, right, forward) from every agent pose (cell, direction) of a
// MiniGrid grid as it is now until the agent faces one of `targets` (face) or stands on one.
// The agent walks on empty cells, open doors, goals and floor, never on lava. For FrozenLake,
// moves (one action each, slips ignored) from every state; direction is ignored.
class DistanceField {
 public:
  static constexpr int kUnreachable = -1;

  DistanceField(const GridCore& g, const std::vector<Pos>& targets, bool face);
  // Distances to the current subgoal's target of `env`.
  static DistanceField ForSubgoal(const Env& env, const Subgoal& subgoal);

  // Actions from pose (x, y, dir) to the target, or kUnreachable.
  int At(int x, int y, int dir) const;
  // The same for a symbolic state (FrozenLake: x = column, y = row).
  int At(const SymbolicState& s) const { return At(s.x, s.y, s.dir); }

 private:
  DistanceField() = default;
  int width_ = 0;
  int height_ = 0;
  std::vector<int16_t> dist_;  // [(y * width + x) * 4 + dir]
};

// Actions from the current state of `env` to its current subgoal (0 when it is done now),
// or DistanceField::kUnreachable.
int SubgoalDistance(const Env& env);
// Actions from the current state of `env` until `subgoal` (the env's current one) is complete:
// the walk to its target (for a drop: to face an empty cell) plus the pickup, drop or toggle
// itself; kUnreachable when it cannot be.
int PhaseCompletionDistance(const Env& env, const Subgoal& subgoal);

}  // namespace mira::env
