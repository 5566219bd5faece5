// Helpers shared by the fuzz targets: a scratch folder for the parsers that read files, and
// the exceptions a parser of outside input may throw (anything else escaping is a bug).
#pragma once

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>

namespace mira::fuzz {

// The input as a string (a copy: libFuzzer's buffer is exactly `size` bytes, no terminator).
inline std::string Input(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// Logs off: the parsers warn about every corrupt entry, which would flood the fuzzer's output.
inline void Quiet() { spdlog::set_level(spdlog::level::off); }

// A private folder under $TMPDIR (or /tmp) for the process, removed at exit.
class ScratchDir {
 public:
  ScratchDir() {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/mira-fuzz-XXXXXX";
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& Path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// The process's scratch folder.
inline const std::filesystem::path& Scratch() {
  static ScratchDir dir;
  return dir.Path();
}

// Writes `bytes` to `path` (a temporary name, then renamed); aborts on failure, which is the
// harness's fault, not the parser's.
inline void WriteScratchFile(const std::filesystem::path& path, std::string_view bytes) {
  std::filesystem::create_directories(path.parent_path());
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) std::abort();
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace mira::fuzz
