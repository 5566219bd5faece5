#include "mira/core/sys.h"

#include <unistd.h>

#include <chrono>
#include <ctime>
#include <fstream>
#include <sstream>

namespace mira::core {

std::string UtcTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

std::string HostName() {
  char buffer[256] = {};
  if (gethostname(buffer, sizeof buffer - 1) != 0) return "unknown";
  return buffer;
}

double MonotonicSeconds() {
  using Clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

namespace {

// The first number in `path` (e.g. cgroup's memory.max, "max" when unlimited), or nullopt.
std::optional<uint64_t> ReadNumber(const std::string& path) {
  std::ifstream in(path);
  uint64_t v = 0;
  if (in >> v) return v;
  return std::nullopt;
}

// The process's cgroup v2 folder ("0::/path" in /proc/self/cgroup), or "".
std::string CgroupDir() {
  std::ifstream in("/proc/self/cgroup");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("0::", 0) == 0) return "/sys/fs/cgroup" + line.substr(3);
  }
  return "";
}

}  // namespace

std::optional<AvailableMemory> AvailableMemoryBytes() {
  std::optional<AvailableMemory> out;
  std::ifstream meminfo("/proc/meminfo");
  std::string line;
  while (std::getline(meminfo, line)) {
    std::istringstream fields(line);
    std::string name;
    uint64_t kib = 0;
    if (fields >> name >> kib && name == "MemAvailable:")
      out = AvailableMemory{kib * 1024, "MemAvailable"};
  }
  if (!out) {
    // Kernels before 3.14 have no MemAvailable: free pages are a lower bound of it.
    const long pages = sysconf(_SC_AVPHYS_PAGES), page = sysconf(_SC_PAGESIZE);
    if (pages > 0 && page > 0) {
      out = AvailableMemory{static_cast<uint64_t>(pages) * static_cast<uint64_t>(page),
                            "free physical pages"};
    }
  }
  // A cgroup limit (a container, a Slurm job) ends the process before the machine runs out.
  const std::string cgroup = CgroupDir();
  if (!cgroup.empty()) {
    const auto max = ReadNumber(cgroup + "/memory.max");
    const auto used = ReadNumber(cgroup + "/memory.current");
    if (max && used) {
      const uint64_t left = *max > *used ? *max - *used : 0;
      if (!out || left < out->bytes) out = AvailableMemory{left, "cgroup memory.max"};
    }
  }
  return out;
}

}  // namespace mira::core
