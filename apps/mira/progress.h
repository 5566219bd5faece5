// The progress line on stderr: redrawn in place on a terminal, plain periodic lines elsewhere.
#pragma once

#include <string>

#include "mira/run/train.h"

namespace mira::app {

// Draws training progress. Mode "bar" redraws one line at most 10 times a second; "plain" prints
// a line every `plain_interval` seconds (and the first iteration); "none" draws nothing.
class TerminalProgress final : public run::ProgressSink {
 public:
  // `mode` is auto|bar|plain|none; auto picks bar when stderr is a terminal.
  TerminalProgress(const std::string& mode, double plain_interval = 10.0);
  ~TerminalProgress() override;

  void OnIteration(const methods::IterationStats& stats, int64_t total_frames) override;
  // Ends the bar's line (if drawn) and prints the summary line, whatever the mode.
  void Finish(const methods::IterationStats& stats, const std::string& outcome);

  // The text of one progress line: the frames against the target (never above 100%: the last
  // batch of whole episodes may overshoot it, and the line then says the target is reached),
  // the ETA from `rate` (frames per second measured in this process), and, when `width` > 0,
  // no longer than `width` characters (fields dropped least useful first: iteration, frames per
  // second, ETA, success, return).
  static std::string Line(const methods::IterationStats& stats, int64_t total_frames, double rate,
                          size_t width = 0);

 private:
  enum class Mode { kBar, kPlain, kNone };
  Mode mode_;
  double plain_interval_;
  double last_draw_ = -1e9;
  bool bar_open_ = false;
  // This process's first iteration: its rate is the ETA's (a resumed run's frames and time
  // include earlier sessions, and the offline prior's questions come before it).
  double first_time_ = -1.0;
  int64_t first_frames_ = 0;
};

// Columns of the terminal on stderr (0 when it is not a terminal or says nothing).
size_t TerminalWidth();

}  // namespace mira::app
