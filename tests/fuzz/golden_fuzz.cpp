// Golden-trace files (recorded reference episodes, FrozenLake tables, tiles, manifests) written
// to a scratch folder and replayed. A malformed file or record throws core::RuntimeError naming
// the file and line; a record that replays differently is a mismatch in the report.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz/fuzz_util.h"
#include "mira/core/error.h"
#include "mira/env/golden.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mira::fuzz::Quiet();
  static const std::filesystem::path path = mira::fuzz::Scratch() / "golden" / "episodes.jsonl";
  mira::fuzz::WriteScratchFile(path, std::string_view(reinterpret_cast<const char*>(data), size));
  try {
    const mira::env::ReplayReport report = mira::env::ReplayGoldenFile(path.string());
    if (report.passed < 0 || report.failed < 0) std::abort();
    if (report.first_mismatches.size() > static_cast<size_t>(mira::env::kMaxReportedMismatches)) {
      std::abort();
    }
  } catch (const mira::core::RuntimeError&) {
  }
  return 0;
}
