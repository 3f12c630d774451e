#include "host/pipeline/training_log.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "host/io/image_file.hpp"
#include "host/networks/trainer.hpp"
#include "host/viz/colours.hpp"
#include "host/viz/plot.hpp"

namespace tuv {

namespace {
std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream s(line);
  std::string cell;
  while (std::getline(s, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}
}  // namespace

int startLossCsv(const fs::path& file, int step) {
  std::vector<std::string> columns{"step", "phase"};
  for (const std::string& c : lossColumns()) columns.push_back(c);
  std::string kept;
  for (const std::string& c : columns) kept += (kept.empty() ? "" : ",") + c;
  kept += "\n";
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> had = cells(line);  // the file's own columns
  std::vector<int> from;                             // where each of today's is in its rows (-1: none)
  for (const std::string& c : columns) {
    const auto at = std::find(had.begin(), had.end(), c);
    from.push_back(at == had.end() ? -1 : int(at - had.begin()));
  }
  int rows = 0, last = 0;
  while (std::getline(in, line)) {
    const std::vector<std::string> row = cells(line);
    int s = 0;
    if (row.size() != had.size() || from[0] < 0 || std::sscanf(row[from[0]].c_str(), "%d", &s) != 1 || s <= last ||
        s > step)
      continue;  // a damaged row, or one past the checkpoint
    std::string out;
    for (int f : from) out += (out.empty() ? "" : ",") + (f < 0 ? std::string("nan") : row[f]);
    kept += out + "\n", last = s, ++rows;
  }
  writeFileAtomic(file, kept);
  return rows;
}

std::vector<std::pair<int, std::vector<double>>> readLossCsv(const fs::path& file) {
  std::vector<std::pair<int, std::vector<double>>> rows;
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<double> v;
    for (const std::string& cell : cells(line)) v.push_back(cell == "nan" ? NAN : std::atof(cell.c_str()));
    if (v.size() != lossColumns().size() + 2) continue;
    rows.emplace_back(int(v[0]), std::vector<double>(v.begin() + 2, v.end()));
  }
  return rows;
}

void plotLosses(const fs::path& model) {
  const auto rows = readLossCsv(model / "loss.csv");
  if (rows.empty()) return;
  const std::vector<std::string>& columns = lossColumns();
  std::vector<CurveSeries> series;
  for (size_t c = 0; c < columns.size(); ++c) {
    CurveSeries s{columns[c], cv::Scalar(hueColour(double(c) / columns.size(), 0.9, 0.8) * 255), {}};
    for (const auto& [step, v] : rows)
      if (std::isfinite(v[c])) s.points.emplace_back(step, v[c]);
    if (!s.points.empty()) series.push_back(std::move(s));
  }
  // The x axis runs to the first series' last step: put the longest first.
  std::stable_sort(series.begin(), series.end(), [](const CurveSeries& a, const CurveSeries& b) {
    return a.points.back().first > b.points.back().first;
  });
  writeImageAtomic(model / "loss.png", plotCurves(series, "tuv train: losses"));
}

std::string csvRow(int step, int phase, const std::vector<double>& losses) {
  std::ostringstream s;
  s.precision(7);
  s << step << ',' << phase;
  for (double v : losses) {
    s << ',';
    if (std::isfinite(v))
      s << v;
    else
      s << "nan";
  }
  s << '\n';
  return s.str();
}

Progress::Progress(bool quiet, int total, int start)
    : quiet_(quiet), live_(!quiet && ::isatty(2)), total_(total), start_(start), shown_(start) {}

void Progress::show(int step, int phase, const std::vector<double>& losses) {
  if (quiet_ || (!live_ && step != total_ && step - shown_ < std::max(1, total_ / 20))) return;
  shown_ = step;
  const double rate = (step - start_) / std::max(secondsSince(begin_), 1e-9);
  // Each term once, in the order of its first column; a term of several columns is their sum.
  std::vector<std::pair<std::string, double>> shown;
  const std::vector<std::string>& terms = lossProgressTerms();
  for (size_t i = 0; i < losses.size(); ++i) {
    if (!std::isfinite(losses[i]) || terms[i].empty()) continue;
    const auto at = std::find_if(shown.begin(), shown.end(), [&](const auto& t) { return t.first == terms[i]; });
    if (at == shown.end())
      shown.emplace_back(terms[i], losses[i]);
    else
      at->second += losses[i];
  }
  std::string line;
  for (const auto& [name, value] : shown) {
    char buf[48];
    std::snprintf(buf, sizeof buf, " %s %.3g", name.c_str(), value);
    line += buf;
  }
  std::fprintf(stderr, "%strain: step %d/%d phase %d%s  %.3g steps/s  ETA %s%s", live_ ? "\r" : "", step, total_, phase,
               line.c_str(), rate, formatDuration((total_ - step) / std::max(rate, 1e-9)).c_str(),
               live_ ? "   " : "\n");
}

void Progress::finish() {
  if (live_) std::fprintf(stderr, "\n");
}

}  // namespace tuv
