#include "host/viz/panels.hpp"

#include <opencv2/imgproc.hpp>

namespace tuv {

cv::Mat labelledPanel(const cv::Mat& bgr8, const std::string& label) {
  cv::Mat out(bgr8.rows + 22, bgr8.cols, CV_8UC3, cv::Scalar::all(255));
  bgr8.copyTo(out(cv::Rect(0, 22, bgr8.cols, bgr8.rows)));
  cv::putText(out, label, {5, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return out;
}

cv::Mat panelRow(const Panels& panels) {
  std::vector<cv::Mat> labelled;
  for (const auto& [image, label] : panels) labelled.push_back(labelledPanel(image, label));
  cv::Mat row;
  cv::hconcat(labelled, row);
  return row;
}

cv::Mat maskOutline(const cv::Mat& bgr8, const cv::Mat& mask) {
  cv::Mat out = bgr8.clone();
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask != 0, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  cv::drawContours(out, contours, -1, cv::Scalar(0, 255, 0), std::max(1, bgr8.cols / 256), cv::LINE_8);
  return out;
}

cv::Mat panelGrid(const Panels& panels, int columns, int width) {
  std::vector<cv::Mat> rows, row;
  for (size_t k = 0; k < panels.size(); ++k) {
    const cv::Mat& image = panels[k].first;
    cv::Mat scaled;
    cv::resize(image, scaled, {width, std::max(1, image.rows * width / image.cols)}, 0, 0, cv::INTER_AREA);
    row.push_back(labelledPanel(scaled, panels[k].second));
    if (static_cast<int>(row.size()) == columns || k + 1 == panels.size()) {
      // Frames of other shapes give panels of other heights: each padded white to the row's tallest.
      int tallest = 0;
      for (const cv::Mat& p : row) tallest = std::max(tallest, p.rows);
      for (cv::Mat& p : row)
        if (p.rows < tallest)
          cv::copyMakeBorder(p, p, 0, tallest - p.rows, 0, 0, cv::BORDER_CONSTANT, cv::Scalar::all(255));
      while (static_cast<int>(row.size()) < columns && rows.size() > 0)  // the last row padded white
        row.push_back(cv::Mat(row[0].size(), CV_8UC3, cv::Scalar::all(255)));
      cv::Mat r;
      cv::hconcat(row, r);
      rows.push_back(r);
      row.clear();
    }
  }
  cv::Mat grid;
  if (!rows.empty()) cv::vconcat(rows, grid);
  return grid;
}

std::vector<size_t> contactFrames(size_t n, size_t count) {
  std::vector<size_t> picks;
  for (size_t k = 0; k < count; ++k) {
    const size_t i = n <= 1 ? 0 : k * (n - 1) / (count - 1);
    if (picks.empty() || picks.back() != i) picks.push_back(i);
  }
  return picks;
}

cv::Mat SideBySideVideo::write(const Panels& panels) {
  const cv::Mat row = panelRow(panels);
  video_.write(row);
  return row;
}

}  // namespace tuv
