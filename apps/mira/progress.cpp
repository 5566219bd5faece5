#include "progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>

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

std::string TerminalProgress::Line(const methods::IterationStats& s, int64_t total_frames) {
  const double done = total_frames > 0 ? static_cast<double>(s.total_timesteps) / total_frames : 1;
  const double mean_fps = s.time_elapsed > 0 ? s.total_timesteps / s.time_elapsed : 0.0;
  const double eta =
      mean_fps > 0 ? static_cast<double>(total_frames - s.total_timesteps) / mean_fps : NAN;
  return fmt::format("iter {}  frames {}/{} ({:.0f}%)  {} f/s  return {}  success {}  ETA {}",
                     s.iterations, s.total_timesteps, total_frames, 100.0 * done, Rate(s.fps),
                     Metric(s.ep_rew_mean, "{:.3f}"), Metric(s.success_rate * 100.0, "{:.1f}%"),
                     Duration(eta));
}

void TerminalProgress::OnIteration(const methods::IterationStats& stats, int64_t total_frames) {
  if (mode_ == Mode::kNone) return;
  const double now = core::MonotonicSeconds();
  const bool last = stats.total_timesteps >= total_frames;
  if (mode_ == Mode::kBar) {
    if (now - last_draw_ < 0.1 && !last) return;
    std::fprintf(stderr, "\r\033[2K%s", Line(stats, total_frames).c_str());
    std::fflush(stderr);
    bar_open_ = true;
  } else {
    if (now - last_draw_ < plain_interval_ && stats.iterations != 1 && !last) return;
    std::fprintf(stderr, "%s\n", Line(stats, total_frames).c_str());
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
