#include "host/pipeline/metrics.hpp"

#include <cmath>
#include <algorithm>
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

void DriftAccumulator::add(const UvMap& a, const UvMap& b, const cv::Mat& flow, const cv::Mat& occlusion) {
  CV_Assert(a.size() == b.size() && flow.size() == a.size() && occlusion.size() == a.size());
  CV_Assert(flow.type() == CV_32FC2 && occlusion.type() == CV_8UC1);
  const double span = options_.tile - 1;
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x) {
      const int part = a.part.at<uint8_t>(y, x);
      if (!part || occlusion.at<uint8_t>(y, x)) continue;
      const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
      const double qx = x + f[0], qy = y + f[1];
      const int x0 = static_cast<int>(std::floor(qx)), y0 = static_cast<int>(std::floor(qy));
      const double fx = qx - x0, fy = qy - y0;
      double w = 0, u = 0, v = 0;
      for (int dy = 0; dy <= 1; ++dy)
        for (int dx = 0; dx <= 1; ++dx) {
          const int xx = x0 + dx, yy = y0 + dy;
          if (xx < 0 || yy < 0 || xx >= b.width() || yy >= b.height() || b.part.at<uint8_t>(yy, xx) != part) continue;
          const double wk = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
          const cv::Vec2f t = b.uv.at<cv::Vec2f>(yy, xx);
          w += wk;
          u += wk * t[0];
          v += wk * t[1];
        }
      if (w <= 1e-9) {
        distances_.push_back(static_cast<float>(options_.partPenalty));
        ++partChanges_;
        continue;
      }
      const cv::Vec2f t = a.uv.at<cv::Vec2f>(y, x);
      distances_.push_back(static_cast<float>(std::hypot((u / w - t[0]) * span, (v / w - t[1]) * span)));
    }
}

DriftStats DriftAccumulator::stats() const {
  DriftStats s;
  s.pixels = distances_.size();
  s.partChanges = partChanges_;
  if (distances_.empty()) return s;
  double sum = 0;
  for (float d : distances_) sum += d;
  s.mean = sum / distances_.size();
  std::vector<float> sorted = distances_;
  const size_t k = std::min(sorted.size() - 1, static_cast<size_t>(std::ceil(0.95 * sorted.size())) - 1);
  std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
  s.p95 = sorted[k];
  return s;
}

}  // namespace tuv
