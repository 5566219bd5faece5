// A guard for JSON from outside (LLM answers, cache entries, graph files): nlohmann's parser
// recurses once per nesting level, so a deeply nested document could exhaust the stack. Parsers
// check the depth first and refuse what is deeper than any real document of ours.
#pragma once

#include <string_view>

namespace mira::core {

inline constexpr int kMaxJsonDepth = 64;

// The deepest nesting of [ and { in `text` outside strings (0 for a scalar).
int JsonNestingDepth(std::string_view text);

}  // namespace mira::core
