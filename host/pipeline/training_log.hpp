#pragma once
// A `tuv train` model folder's log: loss.csv (a row per --log-every steps, its columns
// lossColumns() by name), loss.png, and the progress line with its ETA.
#include <string>
#include <utility>
#include <vector>

#include "host/core/files.hpp"
#include "host/core/timing.hpp"

namespace tuv {

// loss.csv cut back to the rows up to `step`, each step once and in order (a resumed run writes
// the rest again, the same), in today's columns: an older file's rows keep their values by
// column name, "nan" in a column added since. Returns the number of rows kept.
int startLossCsv(const fs::path& file, int step);
std::vector<std::pair<int, std::vector<double>>> readLossCsv(const fs::path& file);  // (step, losses)
void plotLosses(const fs::path& model);  // MODEL/loss.png from MODEL/loss.csv
std::string csvRow(int step, int phase, const std::vector<double>& losses);

// The progress line: live on a terminal, else a line each 1/20th of the run; steps/s and the ETA.
class Progress {
 public:
  Progress(bool quiet, int total, int start);
  void show(int step, int phase, const std::vector<double>& losses);
  void finish();
  double seconds() const { return secondsSince(begin_); }

 private:
  bool quiet_, live_;
  int total_, start_, shown_;
  Clock::time_point begin_ = Clock::now();
};

}  // namespace tuv
