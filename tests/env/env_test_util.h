// Helpers shared by the env and conformance tests: a slow, obviously-correct solver.
#pragma once

#include <deque>
#include <memory>
#include <string>
#include <unordered_set>
#include <vector>

#include "mira/env/minigrid.h"

namespace mira::env::testing {

// Builds a state from rows of 2-character cells: "WW" wall, "  " empty, then a type letter
// (K key, A ball, B box, G goal, V lava, D closed door, L locked door, O open door) and a colour
// letter (R G B P Y, E = grey); ">>", "VV", "<<", "^^" is the agent on an empty cell.
inline MiniGridState Parse(Task task, const std::vector<std::string>& rows, int max_steps = 100) {
  MiniGridState s;
  s.task = task;
  s.height = static_cast<int>(rows.size());
  s.width = static_cast<int>(rows[0].size() / 2);
  s.cells.assign(static_cast<size_t>(s.width) * s.height, kEmptyCell);
  s.max_steps = max_steps;
  s.mission = "test";
  auto colour = [](char c) -> uint8_t {
    switch (c) {
      case 'R': return kRed;
      case 'G': return kGreen;
      case 'B': return kBlue;
      case 'P': return kPurple;
      case 'Y': return kYellow;
      default: return kGrey;
    }
  };
  for (int y = 0; y < s.height; ++y) {
    for (int x = 0; x < s.width; ++x) {
      const char a = rows[y][2 * x];
      const char b = rows[y][2 * x + 1];
      Cell& c = s.At(x, y);
      if (a == 'W') c = kGreyWall;
      if (a == 'K') c = {kKey, colour(b), 0, 0};
      if (a == 'A') c = {kBall, colour(b), 0, 0};
      if (a == 'B') c = {kBox, colour(b), 0, 0};
      if (a == 'G') c = {kGoal, kGreen, 0, 0};
      if (a == 'V' && b == 'R') c = {kLava, kRed, 0, 0};
      if (a == 'D') c = {kDoor, colour(b), kClosed, 0};
      if (a == 'L') c = {kDoor, colour(b), kLocked, 0};
      if (a == 'O') c = {kDoor, colour(b), kOpen, 0};
      const std::string two{a, b};
      const int dir = two == ">>" ? 0 : two == "VV" ? 1 : two == "<<" ? 2 : two == "^^" ? 3 : -1;
      if (dir >= 0) {
        s.agent_pos = {x, y};
        s.agent_dir = dir;
      }
    }
  }
  return s;
}

inline MiniGridEnv Loaded(const MiniGridState& s) {
  EnvParams p;
  p.name = "doorkey";
  MiniGridEnv env(p);
  env.LoadState(s);
  return env;
}

// Everything a MiniGrid step depends on, as bytes (grid, pose, carrying, targets).
inline std::string StateKey(const MiniGridEnv& env) {
  const MiniGridState s = env.ExportState();
  std::string key;
  for (const Cell& c : s.cells)
    key.append({char(c.type), char(c.colour), char(c.state), char(c.tag)});
  key.append({char(s.agent_pos.x), char(s.agent_pos.y), char(s.agent_dir), char(s.carrying.type),
              char(s.carrying.colour), char(s.carrying.tag)});
  for (const Pos& p : s.goto_targets) key.append({char(p.x), char(p.y)});
  return key;
}

// Length of the shortest action sequence that earns a positive reward, found by breadth-first
// search over whole-env states with Clone and Step (the env's own rules, nothing assumed);
// drop and done are left out to keep the state space finite, and so are picking up or toggling
// balls and boxes (no task here needs them; they only multiply the states). -1 when none is
// found within `max_nodes` states.
inline int ShortestSolution(const MiniGridEnv& start, int max_nodes = 100000) {
  static constexpr int kActions[] = {kLeft, kRight, kForward, kPickup, kToggle};
  struct Node {
    std::unique_ptr<Env> env;
    int depth;
  };
  std::deque<Node> queue;
  std::unordered_set<std::string> seen;
  queue.push_back({start.Clone(), 0});
  seen.insert(StateKey(start));
  while (!queue.empty() && static_cast<int>(seen.size()) < max_nodes) {
    Node node = std::move(queue.front());
    queue.pop_front();
    const auto& here = static_cast<const MiniGridEnv&>(*node.env);
    const GridCore& g = here.Core();
    const uint8_t front = g.cells[g.agent + kDirStep[g.dir]].type;
    for (int a : kActions) {
      if ((a == kPickup || a == kToggle) && (front == kBall || front == kBox)) continue;
      auto next = node.env->Clone();
      const StepResult r = next->Step(a);
      if (r.reward > 0) return node.depth + 1;
      if (next->Done()) continue;
      auto& grid = static_cast<MiniGridEnv&>(*next);
      if (!seen.insert(StateKey(grid)).second) continue;
      queue.push_back({std::move(next), node.depth + 1});
    }
  }
  return -1;
}

}  // namespace mira::env::testing
