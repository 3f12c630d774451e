#include "host/viz/colours.hpp"

#include <cmath>

#include <opencv2/imgproc.hpp>

namespace tuv {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

cv::Vec3d hueColour(double hue, double sat, double val) {
  const double r = val * (1 - sat + sat * (0.5 + 0.5 * std::cos(2 * kPi * hue)));
  const double g = val * (1 - sat + sat * (0.5 + 0.5 * std::cos(2 * kPi * (hue - 1.0 / 3))));
  const double b = val * (1 - sat + sat * (0.5 + 0.5 * std::cos(2 * kPi * (hue - 2.0 / 3))));
  return {b, g, r};
}

cv::Mat iuvColours(const UvMap& uv) {
  cv::Mat out(uv.size(), CV_8UC3, cv::Scalar::all(0));
  for (int y = 0; y < uv.height(); ++y)
    for (int x = 0; x < uv.width(); ++x) {
      const int part = uv.part.at<uint8_t>(y, x);
      if (!part) continue;
      const cv::Vec2f t = uv.uv.at<cv::Vec2f>(y, x);
      const cv::Vec3d c = hueColour((part * 7 % 24) / 24.0, 0.35 + 0.6 * t[0], 0.35 + 0.65 * t[1]);
      out.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uint8_t>(c[0] * 255), cv::saturate_cast<uint8_t>(c[1] * 255),
                    cv::saturate_cast<uint8_t>(c[2] * 255));
    }
  return out;
}

cv::Mat errorColours(const cv::Mat& a8, const cv::Mat& b8) {
  cv::Mat error;
  cv::absdiff(a8, b8, error);
  error.convertTo(error, CV_8UC3, 4);
  cv::cvtColor(error, error, cv::COLOR_BGR2GRAY);
  cv::applyColorMap(error, error, cv::COLORMAP_INFERNO);
  return error;
}

}  // namespace tuv
