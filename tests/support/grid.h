// Looking things up in a MiniGrid level, for tests that place states by hand.
#pragma once

#include <cstdint>
#include <optional>

#include "mira/env/minigrid.h"

namespace mira::test {

// The first cell (x-then-y order, as SymbolicState's doors) holding `type`, or nullopt.
inline std::optional<env::Pos> FindCell(const env::MiniGridEnv& e, uint8_t type) {
  for (int x = 0; x < e.Width(); ++x) {
    for (int y = 0; y < e.Height(); ++y) {
      if (e.CellAt(x, y).type == type) return env::Pos{x, y};
    }
  }
  return std::nullopt;
}

}  // namespace mira::test
