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
  void skipRounds(int rounds);     // a case's rounds that will not run (it was skipped)
  void row(const Result& r);       // its last round: the row
  void finish();

 private:
  size_t cases_, steps_, done_ = 0;
  Clock::time_point started_;
};

std::string reportJson(const BenchReport& report);
// Throws InputError naming `file` for anything that is not a tuv-bench/1 report.
BenchReport parseReport(const std::string& text, const std::string& file);

// One case measured in both runs: b's fastest repetition over a's, that ratio over the
// machine's drift, and whether this is beyond the spread.
struct Difference {
  std::string name, device;
  double secondsA = 0, secondsB = 0, ratio = 0;  // the fastest times; b / a: > 1 = slower in b
  double relative = 0;                           // ratio / Comparison::machine: what is judged
  double tolerance = 0;                          // |relative - 1| allowed: max(floor, 2 (spread a + spread b))
  bool flagged = false;
};
struct Comparison {
  std::vector<Difference> differences;
  double machine = 1;    // the median B/A of the host's baselines (1 without any)
  size_t baselines = 0;  // how many
};
// Cases are matched by name and device position (so two single-device runs of different
// devices compare too). Each ratio is divided by the machine's drift between the runs, which
// the host's baselines (cases without a baseline of their own, on the host) measure: two runs
// of one build here ran every case 0.8x as long in the second, minutes later. `floor` is the
// least tolerance: the drift between cases that the repetitions inside a run do not see.
Comparison compareReports(const BenchReport& a, const BenchReport& b, double floor);
// The table of differences; returns how many are flagged.
int printComparison(const Comparison& c, const std::string& nameA, const std::string& nameB);

}  // namespace tuv::bench
