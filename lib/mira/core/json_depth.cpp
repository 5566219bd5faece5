#include "mira/core/json_depth.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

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

std::optional<int64_t> JsonInteger(const nlohmann::json& v, int64_t lo, int64_t hi) {
  int64_t out = 0;
  if (v.is_number_unsigned()) {
    const uint64_t u = v.get<uint64_t>();
    if (u > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) return std::nullopt;
    out = static_cast<int64_t>(u);
  } else if (v.is_number_integer()) {
    out = v.get<int64_t>();
  } else if (v.is_number_float()) {
    // [-2^63, 2^63) is exactly where the truncated value fits an int64_t.
    const double d = std::trunc(v.get<double>());
    if (!(d >= -9223372036854775808.0 && d < 9223372036854775808.0)) return std::nullopt;
    out = static_cast<int64_t>(d);
  } else {
    return std::nullopt;
  }
  if (out < lo || out > hi) return std::nullopt;
  return out;
}

}  // namespace mira::core
