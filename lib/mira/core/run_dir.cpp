#include "mira/core/run_dir.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <nlohmann/json.hpp>
#include <vector>

#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/json_depth.h"
#include "mira/core/run_files.h"

namespace mira::core {
namespace fs = std::filesystem;

namespace {

constexpr const char* kLockName = ".lock";
constexpr const char* kMetaFormat = "mira-meta-v1";  // run/train.cpp writes it

// Temporaries of meta.json's first atomic write: a run killed while it started leaves only these.
bool IsMetaTemporary(const fs::path& p) {
  return p.filename().string().rfind("meta.json.tmp.", 0) == 0;
}

// Why `path`/meta.json is not one mira wrote ("" when it is).
std::string NotOurMeta(const fs::path& meta) {
  std::error_code ec;
  if (!fs::is_regular_file(meta, ec)) return "no meta.json";
  std::string text;
  try {
    text = ReadFile(meta);
  } catch (const RuntimeError& e) {
    return e.what();
  }
  if (JsonNestingDepth(text) > kMaxJsonDepth)
    return "its meta.json is not mira's (nested too deeply)";
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return "its meta.json is not JSON";
  if (!doc.is_object() || doc.value("format", nlohmann::json()) != kMetaFormat) {
    return std::string("its meta.json has no \"format\": \"") + kMetaFormat + "\"";
  }
  return "";
}

// A few of the names in `path` (for the "not a run folder" message).
std::string SomeNames(const fs::path& path) {
  std::error_code ec;
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(path, ec)) {
    if (entry.path().filename() == kLockName) continue;
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  std::string out;
  for (size_t i = 0; i < names.size() && i < 3; ++i) out += (i ? ", " : "") + names[i];
  if (names.size() > 3) out += ", ... (" + std::to_string(names.size()) + " entries)";
  return out;
}

}  // namespace

const char* RunStateName(RunState state) {
  switch (state) {
    case RunState::kAbsent: return "absent";
    case RunState::kUnfinished: return "unfinished";
    case RunState::kFinished: return "finished";
    case RunState::kNotARun: return "not a run";
  }
  return "?";
}

RunState InspectRunDir(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return RunState::kAbsent;
  if (!fs::is_directory(path, ec)) {
    throw RuntimeError("run folder " + path.string() + " exists but is not a folder");
  }
  const RunFolder folder(path);
  if (NotOurMeta(folder.Meta()).empty()) {
    return fs::exists(folder.Summary(), ec) ? RunState::kFinished : RunState::kUnfinished;
  }
  // Without mira's meta.json (written first of all) the folder is ours only when it holds
  // nothing but our lock and what a kill during that first write left.
  for (const auto& entry : fs::directory_iterator(path, ec)) {
    if (entry.path().filename() != kLockName && !IsMetaTemporary(entry.path())) {
      return RunState::kNotARun;
    }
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
  // Another mira process working in the folder is said first, whatever the folder holds (its
  // state is that process's business, so advice on --resume or --overwrite would mislead).
  const fs::path lock_path = path / kLockName;
  int fd = -1;
  struct Closer {
    int& fd;
    ~Closer() {
      if (fd >= 0) ::close(fd);
    }
  } closer{fd};
  const auto in_use = [&] {
    return RuntimeError("run folder " + path.string() + " is in use by another mira process");
  };
  if (std::error_code ec; fs::exists(lock_path, ec)) {
    fd = ::open(lock_path.c_str(), O_RDWR | O_CLOEXEC);
    if (fd >= 0 && ::flock(fd, LOCK_EX | LOCK_NB) != 0) throw in_use();
  }
  const RunState found = InspectRunDir(path);
  if (found == RunState::kNotARun) {
    throw UsageError("run folder " + path.string() + " is not a mira run folder (" +
                     NotOurMeta(RunFolder(path).Meta()) + "; it holds " + SomeNames(path) +
                     "); nothing was deleted; use a new or empty folder");
  }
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
  if (fd < 0) {
    fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      throw RuntimeError("cannot create " + lock_path.string() + ": " + ErrnoText(errno));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) throw in_use();
  }
  RunDir dir(path, found, fd);
  fd = -1;  // the RunDir holds the lock now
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
  if (dir.found_ == RunState::kAbsent) {
    // A run killed during its first write of meta.json: its half-written temporaries go.
    std::error_code ec;
    std::vector<fs::path> leftovers;
    for (const auto& entry : fs::directory_iterator(path, ec)) {
      if (IsMetaTemporary(entry.path())) leftovers.push_back(entry.path());
    }
    for (const fs::path& p : leftovers) {
      if (fs::remove(p, ec)) ++dir.temporaries_removed_;
    }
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
