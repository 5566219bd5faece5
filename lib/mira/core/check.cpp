#include "mira/core/check.h"

namespace mira::core {

void CheckFailed(const char* condition, const char* file, int line, const std::string& message) {
  std::string what = std::string("internal check failed: ") + condition + " at " + file + ":" +
                     std::to_string(line);
  if (!message.empty()) what += " (" + message + ")";
  throw InternalError(what);
}

}  // namespace mira::core
