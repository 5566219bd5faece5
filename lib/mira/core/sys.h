// Small facts about the process and the machine.
#pragma once

#include <string>

namespace mira::core {

// The current time in UTC as ISO 8601 with seconds, e.g. "2026-12-12T17:05:30Z".
std::string UtcTimestamp();
// The machine's host name, or "unknown".
std::string HostName();
// Seconds on a monotonic clock (for elapsed times and rates).
double MonotonicSeconds();

}  // namespace mira::core
