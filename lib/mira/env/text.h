// Text renderings of levels and partial views, for LLM prompts.
#pragma once

#include <string>

#include "mira/env/env.h"

namespace mira::env {

// The whole level in words: size and coordinate convention, walls, lava, objects, the agent's
// pose and carried object, the mission. FrozenLake: the map rows, start, goal, holes, actions.
std::string DescribeLevel(const Env& env);

// What the agent sees now, in words, relative to itself ("2 steps ahead and 1 to the left"):
// MiniGrid from the 7x7 partial observation (unseen cells are not mentioned); FrozenLake the
// four neighbouring tiles.
std::string DescribeView(const Env& env);

}  // namespace mira::env
