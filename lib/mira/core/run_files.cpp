#include "mira/core/run_files.h"

#include <fmt/format.h>

namespace mira::core::run_files {

Path GraphSnapshot(const Path& run, int64_t iteration) {
  return MemoryDir(run) / fmt::format("graph_{:06d}.json", iteration);
}

}  // namespace mira::core::run_files
