// Guards for JSON from outside (LLM answers, cache entries, graph files, server responses):
// nlohmann's parser recurses once per nesting level, so a deeply nested document could exhaust
// the stack; parsers check the depth first and refuse what is deeper than any real document of
// ours. And nlohmann's get<int>() of a number outside the type's range is undefined behaviour,
// so integers from outside are read through JsonInteger.
#pragma once

#include <cstdint>
#include <limits>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string_view>

namespace mira::core {

inline constexpr int kMaxJsonDepth = 64;

// Follows JSON text one character at a time, minding strings and their escapes.
class JsonStringTracker {
 public:
  // True when `c` is structural: outside every string, and not the quote that opens one.
  bool Outside(char c) {
    if (in_string_) {
      if (escaped_) {
        escaped_ = false;
      } else if (c == '\\') {
        escaped_ = true;
      } else if (c == '"') {
        in_string_ = false;
      }
      return false;
    }
    if (c == '"') in_string_ = true;
    return !in_string_;
  }

 private:
  bool in_string_ = false;
  bool escaped_ = false;
};

// The deepest nesting of [ and { in `text` outside strings (0 for a scalar).
int JsonNestingDepth(std::string_view text);

// The integer `v` holds when it is a number in [lo, hi] (a float is truncated, as get<>()
// does); nullopt for anything else (a string, 1e300, NaN, a value outside [lo, hi]).
std::optional<int64_t> JsonInteger(const nlohmann::json& v,
                                   int64_t lo = std::numeric_limits<int64_t>::min(),
                                   int64_t hi = std::numeric_limits<int64_t>::max());

}  // namespace mira::core
