// Test support: run a program and capture what it prints; temporary folders.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace mira::test {

// What a finished child process left behind.
struct ProcessResult {
  int exit_code = -1;  // exit status, or 128 + signal number when killed
  std::string out;     // stdout
  std::string err;     // stderr
};

// Runs `argv` (argv[0] is a path) in `cwd` with extra environment `env` ("K=V"), stdin closed,
// and waits for it; with `kill_after_s` > 0 it is killed with SIGKILL once that many seconds have
// passed (exit_code 137), so a hang fails the test instead of stalling the suite.
ProcessResult RunProcess(const std::vector<std::string>& argv,
                         const std::filesystem::path& cwd = {},
                         const std::vector<std::string>& env = {}, double kill_after_s = 0.0);

// Runs the mira binary under test with `args` (`kill_after_s` as for RunProcess).
ProcessResult RunMira(const std::vector<std::string>& args, const std::filesystem::path& cwd = {},
                      const std::vector<std::string>& env = {}, double kill_after_s = 0.0);

// Path of the mira binary under test, the source tree, and the golden traces (tests/data/golden).
std::filesystem::path MiraBinary();
std::filesystem::path SourceDir();
std::filesystem::path GoldenDir();

// A fresh empty folder under the system temp folder, removed when this object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// Writes `text` to `path` (creating parent folders).
void WriteText(const std::filesystem::path& path, const std::string& text);
// Reads a whole file.
std::string ReadText(const std::filesystem::path& path);
// The lines of `text`, without their newlines.
std::vector<std::string> Lines(const std::string& text);
// The rows of a progress.csv without its wall-clock columns (time/time_elapsed, time/fps),
// which are all that may differ between two runs of one config and seed.
std::vector<std::vector<std::string>> ProgressWithoutTimes(const std::filesystem::path& file);

// A CSV file with its header, cells as written.
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;

  // The index of `column`; throws std::runtime_error when there is none.
  size_t Index(const std::string& column) const;
  // The cells of `column` as numbers (throws on a missing column or a non-number).
  std::vector<double> Numbers(const std::string& column) const;
  // The cells of `column` as written; empty when there is no such column.
  std::vector<std::string> Column(const std::string& column) const;
};
// Reads a CSV file; throws std::runtime_error when it is empty.
Csv ReadCsv(const std::filesystem::path& file);

// Runs the mira binary with `args` in `cwd` (its stderr discarded) and kills it with SIGKILL
// once `watched` has at least `lines` lines (or after 20 s). True when it died of the signal.
bool RunMiraAndKill(const std::vector<std::string>& args, const std::filesystem::path& cwd,
                    const std::filesystem::path& watched, size_t lines);

}  // namespace mira::test
