#include "mira/env/subgoal.h"

#include <algorithm>
#include <array>

#include "mira/core/check.h"
#include "mira/env/frozenlake.h"

namespace mira::env {
namespace {

Pos PosOf(int index) { return {GridCore::X(index), GridCore::Y(index)}; }

// The first cell (x-then-y scan) holding `type` (of `colour`, unless -1), or kNoPos.
int Find(const GridCore& g, uint8_t type, int colour = -1) {
  for (int x = 0; x < g.width; ++x) {
    for (int y = 0; y < g.height; ++y) {
      const Cell& c = g.At(x, y);
      if (c.type == type && (colour < 0 || c.colour == colour)) return GridCore::Index(x, y);
    }
  }
  return kNoPos;
}

Entity EntityOf(uint8_t type) {
  switch (type) {
    case kKey: return Entity::kKey;
    case kDoor: return Entity::kDoor;
    case kGoal: return Entity::kGoal;
    case kBall: return Entity::kBall;
    case kBox: return Entity::kBox;
    case kLava: return Entity::kLava;
    default: return Entity::kNone;
  }
}

Subgoal Make(int stage, Entity entity, int colour, Phase phase, int target, bool face) {
  Subgoal s;
  s.stage = stage;
  s.entity = entity;
  s.colour = colour;
  s.phase = phase;
  s.target = target == kNoPos ? Pos{-1, -1} : PosOf(target);
  s.face = face;
  return s;
}

Subgoal DoorKeySubgoal(const GridCore& g) {
  const int front = g.agent + kDirStep[g.dir];
  const int door = Find(g, kDoor);
  const int goal = Find(g, kGoal);
  if (door == kNoPos || g.cells[door].state == kOpen) {
    return Make(4, Entity::kGoal, -1, Phase::kReach, goal, false);
  }
  const Cell& d = g.cells[door];
  const bool has_key = g.carrying.type == kKey && g.carrying.colour == d.colour;
  if (d.state == kLocked && !has_key) {
    if (g.carrying.type != kEmpty) {
      // A distractor in hand keeps the key from being picked up.
      return Make(0, EntityOf(g.carrying.type), g.carrying.colour, Phase::kDrop, kNoPos, true);
    }
    const int key = Find(g, kKey, d.colour);
    if (key != kNoPos && key == front) return Make(1, Entity::kKey, -1, Phase::kPickup, key, true);
    return Make(0, Entity::kKey, -1, Phase::kNavigate, key, true);
  }
  if (door == front) return Make(3, Entity::kDoor, -1, Phase::kToggle, door, true);
  return Make(2, Entity::kDoor, -1, Phase::kNavigate, door, true);
}

Subgoal RedBlueSubgoal(const GridCore& g) {
  const int front = g.agent + kDirStep[g.dir];
  const bool red_open = g.red_door != kNoPos && g.cells[g.red_door].state == kOpen;
  const int door = red_open ? g.blue_door : g.red_door;
  const int stage = red_open ? 2 : 0;
  const int colour = red_open ? kBlue : kRed;
  if (door == front) return Make(stage + 1, Entity::kDoor, colour, Phase::kToggle, door, true);
  return Make(stage, Entity::kDoor, colour, Phase::kNavigate, door, true);
}

// Walkable cells for the distance fields: the agent may stand there and not die.
bool Walkable(const Cell& c) {
  return c.type == kEmpty || c.type == kFloor || c.type == kGoal ||
         (c.type == kDoor && c.state == kOpen);
}

}  // namespace

const char* EntityName(Entity e) {
  switch (e) {
    case Entity::kNone: return "none";
    case Entity::kKey: return "key";
    case Entity::kDoor: return "door";
    case Entity::kGoal: return "goal";
    case Entity::kBall: return "ball";
    case Entity::kBox: return "box";
    case Entity::kLava: return "lava";
    case Entity::kHole: return "hole";
  }
  return "none";
}

const char* PhaseName(Phase p) {
  switch (p) {
    case Phase::kNavigate: return "navigate";
    case Phase::kPickup: return "pickup";
    case Phase::kDrop: return "drop";
    case Phase::kToggle: return "toggle";
    case Phase::kReach: return "reach";
    case Phase::kAvoid: return "avoid";
  }
  return "navigate";
}

Subgoal MiniGridSubgoal(const GridCore& g) {
  switch (g.task) {
    case Task::kDoorKey:
    case Task::kDistractedDoorKey: return DoorKeySubgoal(g);
    case Task::kRedBlueDoors: return RedBlueSubgoal(g);
    case Task::kLavaCrossing:
      return Make(0, Entity::kGoal, -1, Phase::kReach, Find(g, kGoal), false);
    case Task::kGoToRedBall:
      return Make(0, Entity::kBall, kRed, Phase::kReach, Find(g, kBall, kRed), true);
  }
  return {};
}

Subgoal CurrentSubgoal(const Env& env) {
  if (const auto* grid = dynamic_cast<const MiniGridEnv*>(&env))
    return MiniGridSubgoal(grid->Core());
  if (const auto* lake = dynamic_cast<const FrozenLakeEnv*>(&env)) {
    const int goal = lake->NumStates() - 1;
    Subgoal s;
    s.entity = Entity::kGoal;
    s.phase = Phase::kReach;
    s.target = {goal % lake->Side(), goal / lake->Side()};
    s.face = false;
    return s;
  }
  MIRA_CHECK(false, "CurrentSubgoal: unknown env type");
}

Subgoal FinalSubgoal(const Env& env) {
  if (const auto* grid = dynamic_cast<const MiniGridEnv*>(&env)) {
    const GridCore& g = grid->Core();
    switch (g.task) {
      case Task::kDoorKey:
      case Task::kDistractedDoorKey:
        return Make(4, Entity::kGoal, -1, Phase::kReach, Find(g, kGoal), false);
      case Task::kRedBlueDoors:
        return Make(3, Entity::kDoor, kBlue, Phase::kToggle, g.blue_door, true);
      case Task::kLavaCrossing:
      case Task::kGoToRedBall: return MiniGridSubgoal(g);
    }
  }
  return CurrentSubgoal(env);  // FrozenLake: reach the goal, its only subgoal
}

std::string SubgoalText(const Subgoal& s) {
  std::string object = "the ";
  if (s.colour >= 0) object += std::string(ColourName(s.colour)) + " ";
  object += EntityName(s.entity);
  switch (s.phase) {
    case Phase::kNavigate: return (s.entity == Entity::kGoal ? "approach " : "go to ") + object;
    case Phase::kPickup: return "pick up " + object;
    case Phase::kDrop: return "drop " + object;
    case Phase::kToggle: return (s.entity == Entity::kDoor ? "open " : "toggle ") + object;
    case Phase::kReach: return "reach " + object;
    case Phase::kAvoid: return "avoid " + object;
  }
  return object;
}

std::vector<std::string> SubgoalTokens(const Subgoal& s) {
  std::vector<std::string> tokens = {EntityName(s.entity)};
  if (s.colour >= 0) tokens.emplace_back(ColourName(s.colour));
  tokens.emplace_back(PhaseName(s.phase));
  return tokens;
}

DistanceField::DistanceField(const GridCore& g, const std::vector<Pos>& targets, bool face)
    : width_(g.width), height_(g.height) {
  dist_.assign(static_cast<size_t>(width_) * height_ * 4, kUnreachable);
  auto slot = [&](int x, int y, int dir) { return (y * width_ + x) * 4 + dir; };
  // Multi-source breadth-first search backwards from the completion poses.
  std::vector<std::array<int, 3>> queue;
  queue.reserve(dist_.size());
  auto seed = [&](int x, int y, int dir) {
    if (!g.InGrid(x, y) || !Walkable(g.At(x, y)) || dist_[slot(x, y, dir)] == 0) return;
    dist_[slot(x, y, dir)] = 0;
    queue.push_back({x, y, dir});
  };
  for (const Pos& t : targets) {
    if (!g.InGrid(t.x, t.y)) continue;
    for (int dir = 0; dir < 4; ++dir) {
      if (face) {
        seed(t.x - kDirVec[dir].x, t.y - kDirVec[dir].y, dir);
      } else {
        seed(t.x, t.y, dir);
      }
    }
  }
  for (size_t head = 0; head < queue.size(); ++head) {
    const auto [x, y, dir] = queue[head];
    const int next = dist_[slot(x, y, dir)] + 1;
    auto reach = [&](int px, int py, int pdir) {
      if (!g.InGrid(px, py) || !Walkable(g.At(px, py))) return;
      int16_t& d = dist_[slot(px, py, pdir)];
      if (d != kUnreachable) return;
      d = static_cast<int16_t>(next);
      queue.push_back({px, py, pdir});
    };
    reach(x, y, (dir + 1) & 3);                          // a left turn from dir+1 gives dir
    reach(x, y, (dir + 3) & 3);                          // a right turn from dir-1 gives dir
    reach(x - kDirVec[dir].x, y - kDirVec[dir].y, dir);  // a step forward into (x, y)
  }
}

DistanceField DistanceField::ForSubgoal(const Env& env, const Subgoal& subgoal) {
  if (const auto* grid = dynamic_cast<const MiniGridEnv*>(&env)) {
    const GridCore& g = grid->Core();
    std::vector<Pos> targets;
    if (subgoal.phase == Phase::kDrop) {
      // MiniGrid drops only onto an empty cell ahead: face any of them.
      for (int x = 0; x < g.width; ++x) {
        for (int y = 0; y < g.height; ++y) {
          if (g.At(x, y).type == kEmpty && GridCore::Index(x, y) != g.agent) {
            targets.push_back({x, y});
          }
        }
      }
    } else if (g.task == Task::kGoToRedBall && subgoal.entity == Entity::kBall) {
      // Facing any red ball succeeds.
      for (int x = 0; x < g.width; ++x) {
        for (int y = 0; y < g.height; ++y) {
          if (g.At(x, y).type == kBall && g.At(x, y).colour == kRed) targets.push_back({x, y});
        }
      }
    } else if (subgoal.target.x >= 0) {
      targets.push_back(subgoal.target);
    }
    return DistanceField(g, targets, subgoal.face);
  }
  const auto* lake = dynamic_cast<const FrozenLakeEnv*>(&env);
  MIRA_CHECK(lake != nullptr, "DistanceField: unknown env type");
  DistanceField field;
  const int side = lake->Side();
  field.width_ = side;
  field.height_ = side;
  field.dist_.assign(static_cast<size_t>(side) * side * 4, kUnreachable);
  // Backwards over the intended (unslipped) moves, never through holes.
  const int goal = subgoal.target.y * side + subgoal.target.x;
  std::vector<int> dist(lake->NumStates(), kUnreachable);
  std::vector<int> queue = {goal};
  dist[goal] = 0;
  for (size_t head = 0; head < queue.size(); ++head) {
    const int s = queue[head];
    for (int from = 0; from < lake->NumStates(); ++from) {
      if (dist[from] != kUnreachable || lake->Letter(from) == 'H' || lake->Letter(from) == 'G') {
        continue;
      }
      for (int a = 0; a < kNumFrozenLakeActions; ++a) {
        const int r = from / side;
        const int c = from % side;
        const int nr = a == kLakeDown ? std::min(r + 1, side - 1)
                       : a == kLakeUp ? std::max(r - 1, 0)
                                      : r;
        const int nc = a == kLakeRight  ? std::min(c + 1, side - 1)
                       : a == kLakeLeft ? std::max(c - 1, 0)
                                        : c;
        if (nr * side + nc == s) {
          dist[from] = dist[s] + 1;
          queue.push_back(from);
          break;
        }
      }
    }
  }
  for (int s = 0; s < lake->NumStates(); ++s) {
    for (int dir = 0; dir < 4; ++dir) field.dist_[s * 4 + dir] = static_cast<int16_t>(dist[s]);
  }
  return field;
}

int DistanceField::At(int x, int y, int dir) const {
  if (x < 0 || y < 0 || x >= width_ || y >= height_ || dir < 0 || dir > 3) return kUnreachable;
  return dist_[(y * width_ + x) * 4 + dir];
}

int SubgoalDistance(const Env& env) {
  const Subgoal s = CurrentSubgoal(env);
  return DistanceField::ForSubgoal(env, s).At(env.Symbolic());
}

int PhaseCompletionDistance(const Env& env, const Subgoal& subgoal) {
  const int walk = DistanceField::ForSubgoal(env, subgoal).At(env.Symbolic());
  if (walk == DistanceField::kUnreachable) return walk;
  const bool acts = subgoal.phase == Phase::kPickup || subgoal.phase == Phase::kToggle ||
                    subgoal.phase == Phase::kDrop;
  return walk + (acts ? 1 : 0);
}

}  // namespace mira::env
