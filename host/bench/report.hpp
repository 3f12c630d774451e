#pragma once
// What `tuv bench` shows and keeps: the table printed as the cases are measured, the JSON file
// (stable: schema "tuv-bench/1", keys sorted, for dashboards and CI comparisons), and the
// comparison of two such files (--compare).
#include <string>
#include <vector>

#include "host/bench/suite.hpp"
#include "host/core/timing.hpp"

namespace tuv::bench {

// Prints the limits, then one row a case (stdout), with a progress line on stderr when it is
// a terminal.
class TablePrinter {
 public:
  // `cases` (case, device) pairs, each timed `rounds` times: the progress line counts them all.
  TablePrinter(const BenchReport& report, size_t cases, int rounds = 1);
  void starting(const Result& r);  // the progress line, with an ETA, on a terminal
  void measured();                 // a round of a case done, its row to come
  void row(const Result& r);       // its last round: the row
  void finish();

 private:
  size_t cases_, steps_, done_ = 0;
  Clock::time_point started_;
};

std::string reportJson(const BenchReport& report);
// Throws InputError naming `file` for anything that is not a tuv-bench/1 report.
BenchReport parseReport(const std::string& text, const std::string& file);

// One case measured in both runs: b's fastest repetition over a's, and whether that is beyond
// the spread.
struct Difference {
  std::string name, device;
  double secondsA = 0, secondsB = 0, ratio = 0;  // the fastest times; b / a: > 1 = slower in b
  double tolerance = 0;                          // |ratio - 1| allowed: max(floor, 2 (spread a + spread b))
  bool flagged = false;
};
// Cases are matched by name and device position (so two single-device runs of different
// devices compare too); `floor` is the least tolerance: the drift between runs that the
// repetitions inside one run do not see (three runs of one build here, minutes apart: up to
// 1.5x on calls under a millisecond, mostly within 1.2x).
std::vector<Difference> compareReports(const BenchReport& a, const BenchReport& b, double floor);
// The table of differences; returns how many are flagged.
int printComparison(const std::vector<Difference>& differences, const std::string& nameA, const std::string& nameB);

}  // namespace tuv::bench
