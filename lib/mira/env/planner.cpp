#include "mira/env/planner.h"

#include <memory>

#include "mira/env/frozenlake.h"
#include "mira/env/minigrid.h"

namespace mira::env {

std::vector<int> PlanSubgoal(const Env& env) {
  const Subgoal sub = CurrentSubgoal(env);
  std::vector<int> plan;
  const DistanceField field = DistanceField::ForSubgoal(env, sub);
  SymbolicState s = env.Symbolic();
  int d = field.At(s);
  if (d == DistanceField::kUnreachable) return {};
  const bool lake = dynamic_cast<const FrozenLakeEnv*>(&env) != nullptr;
  while (d > 0) {
    bool moved = false;
    if (lake) {
      // left, down, right, up: (dx, dy)
      static constexpr int kDx[4] = {-1, 0, 1, 0};
      static constexpr int kDy[4] = {0, 1, 0, -1};
      for (int a = 0; a < kNumFrozenLakeActions && !moved; ++a) {
        if (field.At(s.x + kDx[a], s.y + kDy[a], 0) == d - 1) {
          s.x += kDx[a];
          s.y += kDy[a];
          plan.push_back(a);
          moved = true;
        }
      }
    } else {
      const int fx = s.x + kDirVec[s.dir].x, fy = s.y + kDirVec[s.dir].y;
      if (field.At(fx, fy, s.dir) == d - 1) {
        s.x = fx, s.y = fy;
        plan.push_back(kForward);
        moved = true;
      } else if (field.At(s.x, s.y, (s.dir + 3) & 3) == d - 1) {
        s.dir = (s.dir + 3) & 3;
        plan.push_back(kLeft);
        moved = true;
      } else if (field.At(s.x, s.y, (s.dir + 1) & 3) == d - 1) {
        s.dir = (s.dir + 1) & 3;
        plan.push_back(kRight);
        moved = true;
      }
    }
    if (!moved) return {};  // cannot happen for a consistent field
    --d;
  }
  if (sub.phase == Phase::kPickup) plan.push_back(kPickup);
  if (sub.phase == Phase::kToggle) plan.push_back(kToggle);
  if (sub.phase == Phase::kDrop) plan.push_back(kDrop);
  return plan;
}

std::vector<PlannedStep> PlayPlan(const Env& env, int max_steps) {
  std::unique_ptr<Env> e = env.Clone();
  std::vector<PlannedStep> steps;
  // One action at a time, planning again after each: a slip (FrozenLake) is then no surprise.
  while (!e->Done() && static_cast<int>(steps.size()) < max_steps) {
    const std::vector<int> plan = PlanSubgoal(*e);
    if (plan.empty()) break;
    steps.push_back({e->Symbolic(), CurrentSubgoal(*e), plan.front()});
    e->Step(plan.front());
  }
  return steps;
}

}  // namespace mira::env
