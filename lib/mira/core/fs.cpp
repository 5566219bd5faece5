#include "mira/core/fs.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "mira/core/crash_point.h"
#include "mira/core/error.h"

namespace mira::core {
namespace fs = std::filesystem;

std::string ErrnoText(int err) { return std::strerror(err); }

namespace {

// A temporary name beside `path`, unique within this process and across processes.
fs::path TemporaryName(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  return path.parent_path() / (path.filename().string() + ".tmp." + std::to_string(getpid()) + "." +
                               std::to_string(counter.fetch_add(1)));
}

[[noreturn]] void Fail(const fs::path& path, const std::string& what, int err) {
  throw RuntimeError("cannot write " + path.string() + ": " + what + ": " + ErrnoText(err));
}

void SyncFolder(const fs::path& folder) {
  const int fd = ::open(folder.empty() ? "." : folder.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;  // best effort: the rename itself already happened
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

void WriteFileAtomic(const fs::path& path, std::string_view content) {
  const fs::path tmp = TemporaryName(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) Fail(path, "cannot create " + tmp.filename().string(), errno);
  // In two halves, so that a test can kill the process between them (core/crash_point.h).
  const size_t half = content.size() / 2;
  size_t done = 0;
  while (done < content.size()) {
    const size_t until = done < half ? half : content.size();
    const ssize_t n = ::write(fd, content.data() + done, until - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      Fail(path, "write failed", err);
    }
    done += static_cast<size_t>(n);
    if (done == half) CrashPoint("write", path.filename().native());
  }
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    Fail(path, "fsync failed", err);
  }
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    Fail(path, "close failed", err);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    Fail(path, "rename failed", err);
  }
  SyncFolder(path.parent_path());
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw RuntimeError("cannot read " + path.string() + ": " + ErrnoText(errno));
  std::ostringstream out;
  out << in.rdbuf();
  if (in.bad()) throw RuntimeError("cannot read " + path.string() + ": read error");
  return out.str();
}

void CreateDirectories(const fs::path& path) {
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec) throw RuntimeError("cannot create folder " + path.string() + ": " + ec.message());
}

void ReplaceSymlink(const fs::path& target, const fs::path& link) {
  const fs::path tmp = TemporaryName(link);
  std::error_code ec;
  fs::create_symlink(target, tmp, ec);
  if (ec) throw RuntimeError("cannot create link " + tmp.string() + ": " + ec.message());
  if (::rename(tmp.c_str(), link.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    Fail(link, "rename failed", err);
  }
}

}  // namespace mira::core
