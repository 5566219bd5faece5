#include "mira/core/json_depth.h"

#include <algorithm>

namespace mira::core {

int JsonNestingDepth(std::string_view text) {
  int depth = 0, deepest = 0;
  JsonStringTracker strings;
  for (const char c : text) {
    if (!strings.Outside(c)) continue;
    if (c == '[' || c == '{') deepest = std::max(deepest, ++depth);
    if ((c == ']' || c == '}') && depth > 0) --depth;
  }
  return deepest;
}

}  // namespace mira::core
