// Run folders: one per run, created, resumed, overwritten or refused; locked while in use.
#pragma once

#include <filesystem>
#include <string>

#include "mira/core/run_files.h"

namespace mira::core {

// What is in a run folder now.
enum class RunState {
  kAbsent,      // no folder, or an empty one
  kUnfinished,  // a mira run (its meta.json) without summary.json
  kFinished,    // a mira run with summary.json: the run is done
  kNotARun,     // files, but no meta.json written by mira: never emptied, never written into
};

// What the user asked for when the folder exists.
enum class RunOpenMode { kNew, kResume, kOverwrite };

// "absent", "unfinished", "finished", "not a run".
const char* RunStateName(RunState state);

// Reads the state of the folder at `path`.
RunState InspectRunDir(const std::filesystem::path& path);

// An open run folder, locked against other mira processes for as long as it lives.
class RunDir {
 public:
  // Opens `path` according to `mode`:
  //   absent -> created (any mode);
  //   not a run -> a UsageError in every mode (nothing is deleted or written);
  //   unfinished -> kResume continues it, kOverwrite empties it, kNew is a UsageError;
  //   finished -> kOverwrite empties it, kResume opens it with Finished() true (nothing to do),
  //               kNew is a UsageError.
  // An unfinished run being continued loses the temporary files ("<name>.tmp.<pid>.<n>") of
  // atomic writes its killed process left half-written: no other process writes there (the
  // lock), so they can only be leftovers.
  // Throws RuntimeError when the folder cannot be created or another process holds it.
  static RunDir Open(const std::filesystem::path& path, RunOpenMode mode);

  RunDir(RunDir&& other) noexcept;
  RunDir& operator=(RunDir&&) = delete;
  RunDir(const RunDir&) = delete;
  ~RunDir();

  const std::filesystem::path& Path() const { return path_; }
  // Its files and folders.
  RunFolder Folder() const { return RunFolder(path_); }
  // The state found before opening (kAbsent for a run that starts now).
  RunState StateFound() const { return found_; }
  // True when an unfinished run is being continued.
  bool Resuming() const { return found_ == RunState::kUnfinished; }
  // True when the run was already finished (kResume on a finished run).
  bool Finished() const { return found_ == RunState::kFinished; }
  // The half-written temporary files removed when an unfinished run was opened.
  int TemporariesRemoved() const { return temporaries_removed_; }

 private:
  RunDir(std::filesystem::path path, RunState found, int lock_fd);
  std::filesystem::path path_;
  RunState found_;
  int lock_fd_ = -1;
  int temporaries_removed_ = 0;
};

}  // namespace mira::core
