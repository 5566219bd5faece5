// Errors raised at mira's boundaries (config, files, network, CLI); main maps them to exit codes.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace mira::core {

// Bad input from the user: a config file, a --set value, a CLI flag. Exit code 2.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Wrong use of the command line that CLI11 cannot see (conflicting flags, missing run). Exit
// code 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Something failed while running: I/O, a corrupt file, a refused state. Exit code 1.
class RuntimeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A position in a source text ("file:line:col"), used to prefix error messages.
struct SourceLocation {
  // The config file's path as the user gave it; for a --set value kSetPrefix and the assignment
  // ("--set key=value"); "" when unknown.
  std::string file;
  int line = 0;    // 1-based, 0 = unknown
  int column = 0;  // 1-based, 0 = unknown

  static constexpr std::string_view kSetPrefix = "--set ";
  // A location for the command line's `--set assignment`.
  static SourceLocation OfSet(const std::string& assignment) {
    return {std::string(kSetPrefix) + assignment, 0, 0};
  }
  // True when the value came from --set rather than a file.
  bool FromSet() const { return file.starts_with(kSetPrefix); }

  // "file:line:col", "file:line", "file" or "" depending on what is known.
  std::string ToString() const;
};

}  // namespace mira::core
