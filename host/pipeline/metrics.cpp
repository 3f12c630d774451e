#include "host/pipeline/metrics.hpp"

#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

namespace tuv {

namespace {
cv::Mat bgrOf(const cv::Mat& m) {
  if (m.channels() == 3) return m;
  cv::Mat out;
  cv::cvtColor(m, out, m.channels() == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
  return out;
}
}  // namespace

double foregroundPsnr(const cv::Mat& a8, const cv::Mat& b8, const cv::Mat& mask) {
  CV_Assert(a8.size() == b8.size() && mask.size() == a8.size() && a8.depth() == CV_8U && b8.depth() == CV_8U);
  const cv::Mat a = bgrOf(a8), b = bgrOf(b8);
  double sum = 0;
  size_t n = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      if (!mask.at<uint8_t>(y, x)) continue;
      const cv::Vec3b p = a.at<cv::Vec3b>(y, x), q = b.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) {
        const double d = static_cast<double>(p[c]) - q[c];
        sum += d * d;
      }
      n += 3;
    }
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  if (sum == 0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(255.0 * 255.0 / (sum / n));
}

}  // namespace tuv
