#include "support/process.h"

#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

#include "mira/core/csv.h"

extern char** environ;

namespace mira::test {
namespace fs = std::filesystem;

fs::path MiraBinary() { return MIRA_BINARY; }
fs::path SourceDir() { return MIRA_SOURCE_DIR; }
fs::path GoldenDir() { return MIRA_GOLDEN_DIR; }

ProcessResult RunProcess(const std::vector<std::string>& argv, const fs::path& cwd,
                         const std::vector<std::string>& env, double kill_after_s) {
  int out_pipe[2], err_pipe[2];
  if (pipe2(out_pipe, O_CLOEXEC) != 0 || pipe2(err_pipe, O_CLOEXEC) != 0) {
    throw std::runtime_error("pipe failed");
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], 1);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], 2);
  if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());

  std::vector<std::string> environment;
  for (char** e = environ; *e; ++e) environment.emplace_back(*e);
  for (const auto& e : env) environment.push_back(e);
  std::vector<char*> envp, args;
  for (auto& e : environment) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<std::string> argv_copy = argv;
  for (auto& a : argv_copy) args.push_back(a.data());
  args.push_back(nullptr);

  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  close(out_pipe[1]);
  close(err_pipe[1]);
  if (rc != 0) {
    close(out_pipe[0]);
    close(err_pipe[0]);
    throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
  }
  ProcessResult result;
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&result.out, &result.err};
  int open_count = 2;
  char buffer[65536];
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(kill_after_s * 1000));
  bool killed = false;
  while (open_count > 0) {
    int wait_ms = -1;
    if (kill_after_s > 0 && !killed) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) {
        kill(pid, SIGKILL);
        killed = true;
      } else {
        wait_ms = static_cast<int>(std::min<int64_t>(left.count(), 1000));
      }
    }
    const int ready = poll(fds, 2, wait_ms);
    if (ready < 0) {
      if (errno == EINTR) continue;
      break;
    }
    if (ready == 0) continue;
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const ssize_t n = read(fds[i].fd, buffer, sizeof buffer);
      if (n > 0) {
        sinks[i]->append(buffer, static_cast<size_t>(n));
      } else {
        close(fds[i].fd);
        fds[i].fd = -1;
        --open_count;
      }
    }
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

ProcessResult RunMira(const std::vector<std::string>& args, const fs::path& cwd,
                      const std::vector<std::string>& env, double kill_after_s) {
  std::vector<std::string> argv = {MiraBinary().string()};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<std::string> environment = {"NO_COLOR=1"};
  environment.insert(environment.end(), env.begin(), env.end());
  return RunProcess(argv, cwd, environment, kill_after_s);
}

TempDir::TempDir() {
  std::random_device rd;
  const fs::path base = fs::temp_directory_path();
  for (int attempt = 0; attempt < 100; ++attempt) {
    fs::path candidate =
        base / ("mira-test-" + std::to_string(getpid()) + "-" + std::to_string(rd() % 1000000000u));
    std::error_code ec;
    if (fs::create_directory(candidate, ec)) {
      path_ = candidate;
      return;
    }
  }
  throw std::runtime_error("cannot create a temporary folder");
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

void WriteText(const fs::path& path, const std::string& text) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<std::vector<std::string>> ProgressWithoutTimes(const fs::path& file) {
  std::vector<std::vector<std::string>> rows;
  for (const auto& line : Lines(ReadText(file))) {
    auto cells = core::ParseCsvLine(line);
    if (cells.size() < 5) throw std::runtime_error(file.string() + ": short row '" + line + "'");
    cells.erase(cells.begin() + 3, cells.begin() + 5);
    rows.push_back(cells);
  }
  return rows;
}

size_t Csv::Index(const std::string& column) const {
  const auto it = std::find(header.begin(), header.end(), column);
  if (it == header.end()) throw std::runtime_error("no column " + column);
  return static_cast<size_t>(it - header.begin());
}

std::vector<double> Csv::Numbers(const std::string& column) const {
  const size_t i = Index(column);
  std::vector<double> v;
  for (const auto& r : rows) v.push_back(std::stod(r.at(i)));
  return v;
}

std::vector<std::string> Csv::Column(const std::string& column) const {
  const auto it = std::find(header.begin(), header.end(), column);
  if (it == header.end()) return {};
  std::vector<std::string> v;
  for (const auto& r : rows) v.push_back(r.at(static_cast<size_t>(it - header.begin())));
  return v;
}

Csv ReadCsv(const fs::path& file) {
  Csv csv;
  const auto lines = Lines(ReadText(file));
  if (lines.empty()) throw std::runtime_error(file.string() + ": empty");
  csv.header = core::ParseCsvLine(lines[0]);
  for (size_t i = 1; i < lines.size(); ++i) csv.rows.push_back(core::ParseCsvLine(lines[i]));
  return csv;
}

bool RunMiraAndKill(const std::vector<std::string>& args, const fs::path& cwd,
                    const fs::path& watched, size_t lines) {
  std::vector<std::string> argv = {"mira"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> c_argv;
  for (std::string& a : argv) c_argv.push_back(a.data());
  c_argv.push_back(nullptr);
  const std::string binary = MiraBinary().string();
  const pid_t child = fork();
  if (child < 0) throw std::runtime_error("fork failed");
  if (child == 0) {
    if (chdir(cwd.c_str()) != 0) _exit(99);
    const int devnull = open("/dev/null", O_WRONLY);
    if (devnull >= 0) dup2(devnull, STDERR_FILENO);
    execv(binary.c_str(), c_argv.data());
    _exit(98);
  }
  const fs::path file = watched.is_absolute() ? watched : cwd / watched;
  for (int i = 0; i < 20000; ++i) {
    std::error_code ec;
    if (fs::exists(file, ec) && Lines(ReadText(file)).size() >= lines) break;
    usleep(1000);
  }
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  return WIFSIGNALED(status);
}

}  // namespace mira::test
