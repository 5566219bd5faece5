// MIRA_CHECK: invariants inside the core. A failed check is a bug in mira, not bad input.
#pragma once

#include <stdexcept>
#include <string>

namespace mira::core {

// Thrown by MIRA_CHECK; main() reports it as an internal error (exit code 1).
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

[[noreturn]] void CheckFailed(const char* condition, const char* file, int line,
                              const std::string& message);

}  // namespace mira::core

// Names the condition, the source location and an optional message.
#define MIRA_CHECK(cond, ...)                                                         \
  do {                                                                                \
    if (!(cond)) [[unlikely]]                                                         \
      ::mira::core::CheckFailed(#cond, __FILE__, __LINE__, std::string{__VA_ARGS__}); \
  } while (false)
