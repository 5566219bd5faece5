// The progress line on stderr: redrawn in place on a terminal, plain periodic lines elsewhere.
#pragma once

#include <string>

#include "mira/methods/train.h"

namespace mira::app {

// Draws training progress. Mode "bar" redraws one line at most 10 times a second; "plain" prints
// a line every `plain_interval` seconds (and the first iteration); "none" draws nothing.
class TerminalProgress final : public methods::ProgressSink {
 public:
  // `mode` is auto|bar|plain|none; auto picks bar when stderr is a terminal.
  TerminalProgress(const std::string& mode, double plain_interval = 10.0);
  ~TerminalProgress() override;

  void OnIteration(const methods::IterationStats& stats, int64_t total_frames) override;
  // Ends the bar's line (if drawn) and prints the summary line, whatever the mode.
  void Finish(const methods::IterationStats& stats, const std::string& outcome);

  // The text of one progress line (exposed for tests).
  static std::string Line(const methods::IterationStats& stats, int64_t total_frames);

 private:
  enum class Mode { kBar, kPlain, kNone };
  Mode mode_;
  double plain_interval_;
  double last_draw_ = -1e9;
  bool bar_open_ = false;
};

}  // namespace mira::app
