#include "mira/core/run_files.h"

#include <fmt/format.h>

namespace mira::core {

RunFolder::Path RunFolder::GraphSnapshot(int64_t iteration) const {
  return MemoryDir() / fmt::format("graph_{:06d}.json", iteration);
}

}  // namespace mira::core
