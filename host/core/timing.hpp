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

}  // namespace tuv
