#include "host/io/densepose_dump.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include <nlohmann/json.hpp>

#include "host/core/errors.hpp"
#include "host/core/process.hpp"
#include "host/io/iuv_io.hpp"

namespace tuv {

const char* densePoseReaderSource();  // host/io/densepose_dump.py, embedded by CMake

namespace {
// The reader's last line, without the file name it starts with.
std::string readerMessage(const fs::path& log, const fs::path& dump) {
  std::string last = lastLineOf(log);
  const std::string prefix = dump.string() + ": ";
  if (last.rfind(prefix, 0) == 0) last = last.substr(prefix.size());
  return last.empty() ? "the reader failed without a message" : last;
}
}  // namespace

std::vector<DensePoseImage> readDensePoseDump(const fs::path& dump, uint64_t memory, const std::string& memorySource) {
  if (!fs::is_regular_file(dump)) throw InputError(dump.string(), "no such file");
  const std::string interpreter = pythonInterpreter();
  ScratchFolder scratch("tuv-densepose");
  const fs::path script = scratch.path / "densepose_dump.py", log = scratch.path / "reader.log";
  writeFileAtomic(script, densePoseReaderSource());
  int status = 0;
  try {
    status = runProcess(
        {interpreter, script.string(), dump.string(), scratch.path.string(), std::to_string(memory), memorySource},
        log);
  } catch (const Error& e) {
    throw InputError(dump.string(), std::string(e.what()) +
                                        ": the dump reader needs Python 3 with numpy (apt-get install python3-numpy; "
                                        "TUV_PYTHON names another interpreter)");
  }
  if (status != 0) throw InputError(dump.string(), readerMessage(log, dump));

  std::vector<DensePoseImage> images;
  std::string where;
  try {
    const nlohmann::json j = nlohmann::json::parse(readFile(scratch.path / "dump.json"));
    for (const auto& image : j.at("images")) {
      DensePoseImage im;
      where = "entry " + std::to_string(images.size());
      im.fileName = image.at("file_name").get<std::string>();
      for (const auto& d : image.at("detections")) {
        DensePoseDetection det;
        det.score = d.at("score").get<double>();
        const auto box = d.at("box").get<std::vector<double>>();
        if (box.size() != 4) throw Error("a box of " + std::to_string(box.size()) + " numbers");
        det.x0 = box[0], det.y0 = box[1], det.x1 = box[2], det.y1 = box[3];
        try {
          det.chart = readIuvNpy(scratch.path / d.at("chart").get<std::string>());
        } catch (const InputError& e) {  // names the scratch file: say which detection instead
          throw Error(where + ", detection " + std::to_string(im.detections.size()) + ": " +
                      std::string(e.what()).substr(e.file.size() + 2));
        }
        im.detections.push_back(std::move(det));
      }
      images.push_back(std::move(im));
    }
  } catch (const std::exception& e) {
    throw InputError(dump.string(), "the reader's output: " + (where.empty() ? "" : where + ": ") + e.what());
  }
  return images;
}

cv::Rect chartPlacement(const DensePoseDetection& d) {
  return {static_cast<int>(std::trunc(d.x0)), static_cast<int>(std::trunc(d.y0)), d.chart.width(), d.chart.height()};
}

UvMap pasteDetection(const DensePoseDetection& d, int width, int height) {
  UvMap map(width, height);
  const cv::Rect at = chartPlacement(d), inside = at & cv::Rect(0, 0, width, height);
  if (inside.empty()) return map;
  const cv::Rect from(inside.x - at.x, inside.y - at.y, inside.width, inside.height);
  d.chart.part(from).copyTo(map.part(inside));
  d.chart.uv(from).copyTo(map.uv(inside));
  map.uv.setTo(cv::Scalar(0, 0), map.part == 0);
  return map;
}

PersonChoice PersonChoice::parse(const std::string& text) {
  if (text == "largest") return {Kind::Largest, 0};
  if (text == "best") return {Kind::Best, 0};
  size_t used = 0;
  int k = -1;
  try {
    k = std::stoi(text, &used);
  } catch (const std::exception&) {
  }
  if (used != text.size() || k < 0 || text.empty())
    throw UsageError("--person (import.person) " + text + ": expected largest, best or a detection index K >= 0");
  return {Kind::Index, k};
}

namespace {
double overlap(const DensePoseDetection& a, const DensePoseDetection& b) {  // intersection over union
  const double w = std::min(a.x1, b.x1) - std::max(a.x0, b.x0), h = std::min(a.y1, b.y1) - std::max(a.y0, b.y0);
  if (w <= 0 || h <= 0) return 0;
  const double both = w * h;
  return both / (a.area() + b.area() - both);
}

template <class Score>
int bestBy(const std::vector<DensePoseDetection>& ds, Score score) {
  int best = -1;
  for (int i = 0; i < static_cast<int>(ds.size()); ++i)
    if (best < 0 || score(ds[i]) > score(ds[best])) best = i;
  return best;
}
}  // namespace

std::vector<int> choosePersons(const std::vector<DensePoseImage>& images, const PersonChoice& choice) {
  std::vector<int> picks;
  const DensePoseDetection* previous = nullptr;  // the person followed (Largest)
  for (const DensePoseImage& im : images) {
    const auto& ds = im.detections;
    int pick = -1;
    switch (choice.kind) {
      case PersonChoice::Kind::Best:
        pick = bestBy(ds, [](const DensePoseDetection& d) { return d.score; });
        break;
      case PersonChoice::Kind::Index:
        pick = choice.index < static_cast<int>(ds.size()) ? choice.index : -1;
        break;
      case PersonChoice::Kind::Largest:
        if (previous) pick = bestBy(ds, [&](const DensePoseDetection& d) { return overlap(d, *previous); });
        if (pick < 0 || !previous || overlap(ds[pick], *previous) <= 0)
          pick = bestBy(ds, [](const DensePoseDetection& d) { return d.area(); });
        if (pick >= 0) previous = &ds[pick];
        break;
    }
    picks.push_back(pick);
  }
  return picks;
}

}  // namespace tuv
