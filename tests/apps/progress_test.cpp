// The progress line: never above 100%, an ETA from the rate measured now, and within the
// terminal's width.
#include "progress.h"

#include <catch2/catch.hpp>

namespace mira::app {
namespace {

methods::IterationStats Stats(int64_t frames) {
  methods::IterationStats s;
  s.iterations = 12;
  s.total_timesteps = frames;
  s.fps = 5000;
  s.time_elapsed = 600;  // includes an earlier session's time: not the ETA's rate
  s.ep_rew_mean = 0.5;
  s.success_rate = 0.25;
  return s;
}

TEST_CASE("the progress line counts frames against the target and never shows more than 100%",
          "[apps][progress]") {
  const std::string mid = TerminalProgress::Line(Stats(250'000), 1'000'000, 1000.0);
  CHECK_THAT(mid, Catch::Contains("frames 250000/1000000 (25%)"));
  CHECK_THAT(mid, Catch::Contains("return 0.500"));
  CHECK_THAT(mid, Catch::Contains("success 25.0%"));
  // 750k frames to go at the 1000 frames/s measured in this process: 12.5 minutes.
  CHECK_THAT(mid, Catch::Contains("ETA 12:30"));
  // Just short of the target: 99%, not a rounded 100%.
  CHECK_THAT(TerminalProgress::Line(Stats(999'900), 1'000'000, 1000.0), Catch::Contains("(99%)"));
  // A last batch of whole episodes overshoots the target: reached, no ETA, no 101%.
  const std::string over = TerminalProgress::Line(Stats(1'004'800), 1'000'000, 1000.0);
  CHECK_THAT(over, Catch::Contains("frames 1004800 (target 1000000 reached)"));
  CHECK_THAT(over, !Catch::Contains("%)"));
  CHECK_THAT(over, !Catch::Contains("ETA"));
  // No rate yet: the ETA is unknown.
  CHECK_THAT(TerminalProgress::Line(Stats(1000), 1'000'000, 0.0), Catch::Contains("ETA ?"));
}

TEST_CASE("the progress line fits the width, dropping the least useful fields first",
          "[apps][progress]") {
  const methods::IterationStats s = Stats(250'000);
  const std::string full = TerminalProgress::Line(s, 1'000'000, 1000.0);
  CHECK(TerminalProgress::Line(s, 1'000'000, 1000.0, 0) == full);
  CHECK(TerminalProgress::Line(s, 1'000'000, 1000.0, full.size()) == full);
  for (size_t width : {100, 79, 59, 40, 20, 5}) {
    const std::string line = TerminalProgress::Line(s, 1'000'000, 1000.0, width);
    INFO("width " << width << ": " << line);
    CHECK(line.size() <= width);
  }
  // At 59 columns (a 60-column terminal) the iteration and rate go first; frames, return and
  // success stay.
  const std::string narrow = TerminalProgress::Line(s, 1'000'000, 1000.0, 59);
  CHECK_THAT(narrow, !Catch::Contains("iter 12"));
  CHECK_THAT(narrow, !Catch::Contains("f/s"));
  CHECK_THAT(narrow, Catch::Contains("frames 250000/1000000 (25%)"));
  CHECK_THAT(narrow, Catch::Contains("return 0.500"));
}

}  // namespace
}  // namespace mira::app
