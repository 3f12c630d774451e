#include "host/viz/plot.hpp"

#include <cmath>

#include <opencv2/imgproc.hpp>

namespace tuv {

cv::Mat plotCurves(const std::vector<CurveSeries>& series, const std::string& title) {
  const int w = 640, h = 360, left = 70, right = 20, top = 30, bottom = 40;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar::all(255));
  cv::putText(img, title, {left, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (series.empty() || series.front().points.size() < 2) return img;
  double lo = INFINITY, hi = 0;
  for (size_t i = 0; i < series.front().points.size(); ++i)
    for (const auto& s : series)
      if (i < s.points.size() && s.points[i].second > 0)
        lo = std::min(lo, s.points[i].second), hi = std::max(hi, s.points[i].second);
  if (!(hi > lo)) hi = lo * 10;
  const double l0 = std::floor(std::log10(lo)), l1 = std::ceil(std::log10(hi));
  const int last = series.front().points.back().first;
  auto at = [&](int step, double v) {
    const double fx = last > 0 ? double(step) / last : 0, fy = (std::log10(std::max(v, lo)) - l0) / (l1 - l0);
    return cv::Point(left + static_cast<int>(fx * (w - left - right)),
                     h - bottom - static_cast<int>(fy * (h - top - bottom)));
  };
  cv::rectangle(img, {left, top}, {w - right, h - bottom}, cv::Scalar(0, 0, 0));
  for (double d = l0; d <= l1; ++d) {
    const cv::Point p = at(0, std::pow(10.0, d));
    cv::line(img, p, {w - right, p.y}, cv::Scalar(220, 220, 220));
    cv::putText(img, "1e" + std::to_string(static_cast<int>(d)), {8, p.y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(img, "step " + std::to_string(last), {w - right - 80, h - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  int legendY = top + 15;
  for (const auto& s : series) {
    for (size_t i = 1; i < s.points.size(); ++i)
      cv::line(img, at(s.points[i - 1].first, s.points[i - 1].second), at(s.points[i].first, s.points[i].second),
               s.colour, 2, cv::LINE_AA);
    cv::putText(img, s.name, {w - right - 90, legendY}, cv::FONT_HERSHEY_SIMPLEX, 0.45, s.colour, 1, cv::LINE_AA);
    legendY += 16;
  }
  return img;
}

}  // namespace tuv
