// Crash points: named places where a test can make the process kill itself with SIGKILL, to prove
// that a run killed at exactly that moment (mid-rollout, mid-update, half-way through writing a
// checkpoint, a graph snapshot or a cache entry) resumes with nothing lost.
//
// The environment variable MIRA_CRASH_AT="<point>[@<name part>]:<n>" arms one point: the n-th time
// (from 1) the process passes `point` with a detail containing <name part>, it sends itself
// SIGKILL. Points: "rollout" (each step of a rollout), "update" (each PPO minibatch),
// "write" (an atomic file write, half of its bytes written; the detail is the file name).
// Unset (always, outside tests), a crash point costs one relaxed atomic load.
#pragma once

#include <string_view>

namespace mira::core {

void CrashPointSlow(std::string_view point, std::string_view detail);

namespace detail {
// 1 once MIRA_CRASH_AT has been read and names a point; 0 when it is unset.
int CrashPointsArmed();
}  // namespace detail

inline void CrashPoint(std::string_view point, std::string_view detail = {}) {
  if (detail::CrashPointsArmed()) CrashPointSlow(point, detail);
}

}  // namespace mira::core
