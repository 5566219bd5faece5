// A guard for JSON from outside (LLM answers, cache entries, graph files): nlohmann's parser
// recurses once per nesting level, so a deeply nested document could exhaust the stack. Parsers
// check the depth first and refuse what is deeper than any real document of ours.
#pragma once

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

}  // namespace mira::core
