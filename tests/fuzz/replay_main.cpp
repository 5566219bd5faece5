// The main of a fuzz target in builds without libFuzzer: runs every file of the folders given
// on the command line through LLVMFuzzerTestOneInput once. A crash, a sanitizer report or an
// exception escaping the target fails the run; so does finding no input at all (a corpus
// folder that went missing must not pass silently). Folders that do not exist are skipped
// (a target may have no regression inputs yet); `--require DIR` makes DIR mandatory.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool required = arg == "--require";
    if (required && ++i >= argc) {
      std::fprintf(stderr, "usage: %s [--require] DIR...\n", argv[0]);
      return 2;
    }
    const fs::path dir = argv[i];
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) {
      if (!required) continue;
      std::fprintf(stderr, "replay: %s is not a folder\n", dir.c_str());
      return 1;
    }
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.is_regular_file()) files.push_back(entry.path());
    }
  }
  if (files.empty()) {
    std::fprintf(stderr, "replay: no inputs found\n");
    return 1;
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& file : files) {
    std::ifstream in(file, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (!in.good() && !in.eof()) {
      std::fprintf(stderr, "replay: cannot read %s\n", file.c_str());
      return 1;
    }
    std::fprintf(stderr, "replay: %s (%zu bytes)\n", file.c_str(), bytes.size());
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  }
  std::fprintf(stderr, "replay: %zu inputs ran\n", files.size());
  return 0;
}
