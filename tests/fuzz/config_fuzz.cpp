// Experiment configs and --set values. The input is a config file, optionally followed by a
// NUL byte and --set assignments separated by NUL bytes. The file is written to a scratch
// folder beside a base file it may extend (base/common.yaml) and loaded as `mira train` does;
// a bad config throws core::ConfigError. A config that loads prints (ToYaml) to one that loads
// to the same config.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "fuzz/fuzz_util.h"
#include "mira/core/error.h"
#include "mira/experiment/experiment.h"

namespace {

using namespace mira;

constexpr std::string_view kBase =
    "seed: 0\n"
    "env:\n"
    "  num_envs: 16\n"
    "  train_levels: {count: 64, start: 0}\n"
    "eval:\n"
    "  unseen_levels: {count: 100, start: 100000}\n"
    "train:\n"
    "  stats_window: 100\n";

const std::filesystem::path& Folder() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d = fuzz::Scratch() / "configs";
    fuzz::WriteScratchFile(d / "base" / "common.yaml", kBase);
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fuzz::Quiet();
  const std::string input = fuzz::Input(data, size);
  const size_t nul = input.find('\0');
  const std::string file_text = input.substr(0, nul);
  std::vector<std::string> sets;
  for (size_t at = nul; at != std::string::npos;) {
    const size_t next = input.find('\0', at + 1);
    sets.push_back(input.substr(at + 1, next == std::string::npos ? next : next - at - 1));
    at = next;
  }
  const std::filesystem::path file = Folder() / "fuzz.yaml";
  fuzz::WriteScratchFile(file, file_text);
  std::string yaml;
  try {
    yaml = experiment::LoadExperiment(file, sets).config.ToYaml();
  } catch (const core::ConfigError&) {
    return 0;
  }
  const std::filesystem::path resolved = Folder() / "resolved.yaml";
  fuzz::WriteScratchFile(resolved, yaml);
  const std::string again = experiment::LoadExperiment(resolved, {}).config.ToYaml();
  if (again != yaml) std::abort();
  return 0;
}
