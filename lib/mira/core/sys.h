// Small facts about the process and the machine.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace mira::core {

// The current time in UTC as ISO 8601 with seconds, e.g. "2026-12-12T17:05:30Z".
std::string UtcTimestamp();
// The machine's host name, or "unknown".
std::string HostName();
// Seconds on a monotonic clock (for elapsed times and rates).
double MonotonicSeconds();

// Memory this process could still allocate without swapping, in bytes, and where the figure
// comes from: the kernel's MemAvailable (/proc/meminfo), lowered to what the cgroup's
// memory.max leaves (a container or a Slurm job); nullopt when neither can be read.
struct AvailableMemory {
  uint64_t bytes = 0;
  std::string source;  // "MemAvailable" or "cgroup memory.max"
};
std::optional<AvailableMemory> AvailableMemoryBytes();

}  // namespace mira::core
