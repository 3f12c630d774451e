#pragma once
// Side-by-side pictures and videos for people: labelled panels in a row, contact sheets of a
// few frames, and one side-by-side video writer for every stage that makes one.
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "host/io/video_file.hpp"

namespace tuv {

// An image with its label on a white strip above it: a panel of a side-by-side picture or video.
cv::Mat labelledPanel(const cv::Mat& bgr8, const std::string& label);

// (image, label) pairs side by side, each a labelled panel.
using Panels = std::vector<std::pair<cv::Mat, std::string>>;
cv::Mat panelRow(const Panels& panels);

// `bgr8` with the outline of `mask` (CV_8UC1, nonzero = the person) drawn over it, in green.
cv::Mat maskOutline(const cv::Mat& bgr8, const cv::Mat& mask);

// Labelled panels in a grid of `columns`, each scaled to `width` pixels wide (a contact sheet).
cv::Mat panelGrid(const Panels& panels, int columns, int width);

// Which frames of n a contact sheet shows: up to `count`, evenly spread, first and last included.
std::vector<size_t> contactFrames(size_t n, size_t count = 4);

// A video of panel rows (input | variant | ...), written atomically like VideoFile.
class SideBySideVideo {
 public:
  SideBySideVideo(fs::path path, double fps) : video_(std::move(path), fps) {}
  // Writes one row; returns it (callers keep one as a still picture).
  cv::Mat write(const Panels& panels);
  void finish() { video_.finish(); }

 private:
  VideoFile video_;
};

}  // namespace tuv
