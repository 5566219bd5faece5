#include "mira/core/run_dir.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <vector>

#include "mira/core/error.h"
#include "mira/core/fs.h"

namespace mira::core {
namespace fs = std::filesystem;

namespace {

constexpr const char* kLockName = ".lock";

}  // namespace

const char* RunStateName(RunState state) {
  switch (state) {
    case RunState::kAbsent: return "absent";
    case RunState::kUnfinished: return "unfinished";
    case RunState::kFinished: return "finished";
  }
  return "?";
}

RunState InspectRunDir(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return RunState::kAbsent;
  if (!fs::is_directory(path, ec)) {
    throw RuntimeError("run folder " + path.string() + " exists but is not a folder");
  }
  if (fs::exists(path / "summary.json", ec)) return RunState::kFinished;
  for (const auto& entry : fs::directory_iterator(path, ec)) {
    if (entry.path().filename() != kLockName) return RunState::kUnfinished;
  }
  return RunState::kAbsent;
}

RunDir::RunDir(fs::path path, RunState found, int lock_fd)
    : path_(std::move(path)), found_(found), lock_fd_(lock_fd) {}

RunDir::RunDir(RunDir&& other) noexcept
    : path_(std::move(other.path_)), found_(other.found_), lock_fd_(other.lock_fd_) {
  other.lock_fd_ = -1;
}

RunDir::~RunDir() {
  if (lock_fd_ >= 0) ::close(lock_fd_);  // closing releases the flock
}

RunDir RunDir::Open(const fs::path& path, RunOpenMode mode) {
  const RunState found = InspectRunDir(path);
  if (found == RunState::kUnfinished && mode == RunOpenMode::kNew) {
    throw UsageError("run folder " + path.string() +
                     " holds an unfinished run; pass --resume to continue it or --overwrite to "
                     "start it again");
  }
  if (found == RunState::kFinished && mode == RunOpenMode::kNew) {
    throw UsageError("run folder " + path.string() +
                     " holds a finished run (summary.json); pass --overwrite to replace it");
  }
  CreateDirectories(path);
  const fs::path lock_path = path / kLockName;
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw RuntimeError("cannot create " + lock_path.string() + ": " + ErrnoText(errno));
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    throw RuntimeError("run folder " + path.string() + " is in use by another mira process");
  }
  RunDir dir(path, found, fd);
  if (mode == RunOpenMode::kOverwrite && found != RunState::kAbsent) {
    // Remove what the old run wrote; the lock file stays (we hold it).
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(path, ec)) {
      if (entry.path().filename() == kLockName) continue;
      fs::remove_all(entry.path(), ec);
      if (ec) throw RuntimeError("cannot remove " + entry.path().string() + ": " + ec.message());
    }
    dir.found_ = RunState::kAbsent;
  }
  if (dir.found_ == RunState::kUnfinished) {
    std::error_code ec;
    std::vector<fs::path> leftovers;
    for (auto it = fs::recursive_directory_iterator(path, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (it->is_regular_file(ec) && name.find(".tmp.") != std::string::npos) {
        leftovers.push_back(it->path());
      }
    }
    for (const fs::path& p : leftovers) {
      if (fs::remove(p, ec)) ++dir.temporaries_removed_;
    }
  }
  return dir;
}

}  // namespace mira::core
