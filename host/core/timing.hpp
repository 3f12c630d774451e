#pragma once
// Wall-clock timing for progress lines and reports (never for a test's pass/fail).
#include <chrono>
#include <cstdio>
#include <string>

namespace tuv {

using Clock = std::chrono::steady_clock;

inline double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// "12.3"; "not finished" for a negative time.
inline std::string formatSeconds(double seconds) {
  if (seconds < 0) return "not finished";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", seconds);
  return buf;
}

// "12.3s", or "2m05s" from a minute on, "1h02m" from an hour on: ETAs and run times.
inline std::string formatDuration(double s) {
  if (s < 60) return formatSeconds(s) + "s";
  char buf[32];
  const int whole = static_cast<int>(s);
  if (whole < 3600)
    std::snprintf(buf, sizeof buf, "%dm%02ds", whole / 60, whole % 60);
  else
    std::snprintf(buf, sizeof buf, "%dh%02dm", whole / 3600, whole / 60 % 60);
  return buf;
}

}  // namespace tuv
