#include "mira/core/crash_point.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace mira::core {
namespace {

struct Armed {
  std::string point;
  std::string name_part;
  long long at = 0;
  std::atomic<long long> passed{0};
};

// Parses MIRA_CRASH_AT once; a malformed value is reported and ignored (never a silent no-op).
Armed* Parse() {
  const char* value = std::getenv("MIRA_CRASH_AT");
  if (value == nullptr || *value == '\0') return nullptr;
  const std::string text = value;
  const size_t colon = text.rfind(':');
  auto* armed = new Armed;  // lives until exit, like the process it is about to kill
  armed->point = text.substr(0, colon == std::string::npos ? text.size() : colon);
  const size_t at = armed->point.find('@');
  if (at != std::string::npos) {
    armed->name_part = armed->point.substr(at + 1);
    armed->point.resize(at);
  }
  char* end = nullptr;
  armed->at = colon == std::string::npos ? 0 : std::strtoll(text.c_str() + colon + 1, &end, 10);
  if (armed->point.empty() || armed->at <= 0 || end == nullptr || *end != '\0') {
    std::fprintf(stderr, "mira: MIRA_CRASH_AT='%s' is not <point>[@<name part>]:<n>; ignored\n",
                 value);
    delete armed;
    return nullptr;
  }
  return armed;
}

Armed* Get() {
  static Armed* armed = Parse();
  return armed;
}

}  // namespace

namespace detail {
int CrashPointsArmed() {
  static const std::atomic<int> armed{Get() != nullptr ? 1 : 0};
  return armed.load(std::memory_order_relaxed);
}
}  // namespace detail

void CrashPointSlow(std::string_view point, std::string_view detail) {
  Armed* armed = Get();
  if (armed == nullptr || point != armed->point) return;
  if (!armed->name_part.empty() && detail.find(armed->name_part) == std::string_view::npos) return;
  if (armed->passed.fetch_add(1) + 1 == armed->at) {
    ::kill(::getpid(), SIGKILL);
    ::pause();
  }
}

}  // namespace mira::core
