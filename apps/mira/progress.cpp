#include "progress.h"

#include <fmt/format.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "mira/core/sys.h"

namespace mira::app {

namespace {

std::string Rate(double fps) {
  if (fps >= 1e6) return fmt::format("{:.2f}M", fps / 1e6);
  if (fps >= 1e3) return fmt::format("{:.1f}k", fps / 1e3);
  return fmt::format("{:.0f}", fps);
}

std::string Duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const auto s = static_cast<int64_t>(seconds + 0.5);
  if (s >= 3600) return fmt::format("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60);
  return fmt::format("{}:{:02}", s / 60, s % 60);
}

std::string Metric(double v, const char* format) {
  return std::isnan(v) ? std::string("-") : fmt::format(fmt::runtime(format), v);
}

}  // namespace

TerminalProgress::TerminalProgress(const std::string& mode, double plain_interval)
    : plain_interval_(plain_interval) {
  if (mode == "bar") {
    mode_ = Mode::kBar;
  } else if (mode == "plain") {
    mode_ = Mode::kPlain;
  } else if (mode == "none") {
    mode_ = Mode::kNone;
  } else {
    mode_ = ::isatty(STDERR_FILENO) == 1 ? Mode::kBar : Mode::kPlain;
  }
}

TerminalProgress::~TerminalProgress() {
  if (bar_open_) std::fputc('\n', stderr);
}

std::string TerminalProgress::Line(const methods::IterationStats& s, int64_t total_frames,
                                   double rate, size_t width) {
  const bool reached = total_frames <= 0 || s.total_timesteps >= total_frames;
  const std::string frames =
      reached ? fmt::format("frames {} (target {} reached)", s.total_timesteps, total_frames)
              : fmt::format("frames {}/{} ({:.0f}%)", s.total_timesteps, total_frames,
                            std::min(99.0, 100.0 * static_cast<double>(s.total_timesteps) /
                                               static_cast<double>(total_frames)));
  const double eta = rate > 0 ? static_cast<double>(total_frames - s.total_timesteps) / rate : NAN;
  // Display order, with the priority of each field (lower goes first when the line is long).
  struct Field {
    std::string text;
    int priority;
  };
  std::vector<Field> fields = {
      {fmt::format("iter {}", s.iterations), 0},
      {frames, 5},
      {fmt::format("{} f/s", Rate(s.fps)), 1},
      {"return " + Metric(s.ep_rew_mean, "{:.3f}"), 4},
      {"success " + Metric(s.success_rate * 100.0, "{:.1f}%"), 3},
  };
  if (!reached) fields.push_back({"ETA " + Duration(eta), 2});
  const auto join = [&] {
    std::string line;
    for (const Field& f : fields) line += (line.empty() ? "" : "  ") + f.text;
    return line;
  };
  std::string line = join();
  while (width > 0 && line.size() > width && fields.size() > 1) {
    const auto least =
        std::min_element(fields.begin(), fields.end(),
                         [](const Field& a, const Field& b) { return a.priority < b.priority; });
    fields.erase(least);
    line = join();
  }
  if (width > 0 && line.size() > width) line.resize(width);
  return line;
}

size_t TerminalWidth() {
  winsize w{};
  if (::ioctl(STDERR_FILENO, TIOCGWINSZ, &w) == 0 && w.ws_col > 0) return w.ws_col;
  if (const char* c = std::getenv("COLUMNS")) {
    const long n = std::strtol(c, nullptr, 10);
    if (n > 0) return static_cast<size_t>(n);
  }
  return 0;
}

void TerminalProgress::OnIteration(const methods::IterationStats& stats, int64_t total_frames) {
  if (mode_ == Mode::kNone) return;
  const double now = core::MonotonicSeconds();
  if (first_time_ < 0) {
    first_time_ = now;
    first_frames_ = stats.total_timesteps;
  }
  const double rate =
      now > first_time_ + 1e-6
          ? static_cast<double>(stats.total_timesteps - first_frames_) / (now - first_time_)
          : stats.fps;
  const bool last = stats.total_timesteps >= total_frames;
  if (mode_ == Mode::kBar) {
    if (now - last_draw_ < 0.1 && !last) return;
    // One column short of the width: a line that fills the last column wraps on some terminals
    // and leaves a stale line behind every redraw.
    const size_t width = TerminalWidth();
    std::fprintf(stderr, "\r\033[2K%s",
                 Line(stats, total_frames, rate, width > 1 ? width - 1 : 0).c_str());
    std::fflush(stderr);
    bar_open_ = true;
  } else {
    if (now - last_draw_ < plain_interval_ && stats.iterations != 1 && !last) return;
    std::fprintf(stderr, "%s\n", Line(stats, total_frames, rate).c_str());
  }
  last_draw_ = now;
}

void TerminalProgress::Finish(const methods::IterationStats& s, const std::string& outcome) {
  if (bar_open_) {
    std::fputc('\n', stderr);
    bar_open_ = false;
  }
  const double mean_fps = s.time_elapsed > 0 ? s.total_timesteps / s.time_elapsed : 0.0;
  std::fprintf(stderr, "%s: %ld frames in %s (%s f/s), %ld episodes, return %s, success %s\n",
               outcome.c_str(), static_cast<long>(s.total_timesteps),
               Duration(s.time_elapsed).c_str(), Rate(mean_fps).c_str(),
               static_cast<long>(s.episodes), Metric(s.ep_rew_mean, "{:.3f}").c_str(),
               Metric(s.success_rate * 100.0, "{:.1f}%").c_str());
}

}  // namespace mira::app
