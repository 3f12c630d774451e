#include "host/masks/background_model.hpp"

#include <opencv2/imgproc.hpp>

namespace tuv {

cv::Mat clearanceWeight(const cv::Mat& support, double clearance) {
  if (cv::countNonZero(support) == 0) return cv::Mat(support.size(), CV_32F, cv::Scalar(1));
  cv::Mat distance;
  cv::distanceTransform(support == 0, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  return cv::min(distance / clearance, 1.0);
}

namespace {
// One pixel: the largest group of samples that agree with one of them, counted by weight. A
// median would do where the person covers the pixel in under half the frames; a person
// turning on the spot covers the pixels beside their support most of the time, and the
// mode still finds the background in the few frames that show it.
void modeOfSamples(const std::vector<cv::Vec3b>& c, const std::vector<float>& w, int tolerance, cv::Vec3f& colour,
                   float& weight) {
  const size_t n = c.size();
  float best = 0;
  size_t bestIndex = 0;
  for (size_t k = 0; k < n; ++k) {
    if (w[k] <= 0) continue;
    float score = 0;
    for (size_t j = 0; j < n; ++j) {
      const int d = std::max({std::abs(c[j][0] - c[k][0]), std::abs(c[j][1] - c[k][1]), std::abs(c[j][2] - c[k][2])});
      if (d <= tolerance) score += w[j];
    }
    score *= w[k];  // a centre near the person is itself less likely background
    if (score > best) best = score, bestIndex = k;
  }
  cv::Vec3f sum(0, 0, 0);
  float total = 0;
  if (best > 0) {
    const cv::Vec3b& centre = c[bestIndex];
    for (size_t j = 0; j < n; ++j) {
      const int d =
          std::max({std::abs(c[j][0] - centre[0]), std::abs(c[j][1] - centre[1]), std::abs(c[j][2] - centre[2])});
      if (d > tolerance || w[j] <= 0) continue;
      sum += cv::Vec3f(c[j][0], c[j][1], c[j][2]) * w[j];
      total += w[j];
    }
  }
  colour = total > 0 ? sum / total : cv::Vec3f(0, 0, 0);
  weight = total;
}
}  // namespace

BackgroundModel buildBackgroundModel(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& supports,
                                     const BackgroundModelOptions& options) {
  BackgroundModel model;
  if (frames.empty()) return model;
  const cv::Size size = frames[0].size();
  std::vector<cv::Mat> weights;
  for (const cv::Mat& s : supports) weights.push_back(clearanceWeight(s, options.clearance));
  model.colour.create(size, CV_32FC3);
  model.weight.create(size, CV_32F);
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    std::vector<cv::Vec3b> c(frames.size());
    std::vector<float> w(frames.size());
    for (int y = rows.start; y < rows.end; ++y)
      for (int x = 0; x < size.width; ++x) {
        for (size_t k = 0; k < frames.size(); ++k) {
          c[k] = frames[k].at<cv::Vec3b>(y, x);
          w[k] = weights[k].at<float>(y, x);
        }
        modeOfSamples(c, w, options.tolerance, model.colour.at<cv::Vec3f>(y, x), model.weight.at<float>(y, x));
      }
  });
  return model;
}

double backgroundAgreement(const BackgroundModel& model, const std::vector<cv::Mat>& frames,
                           const std::vector<cv::Mat>& supports, const BackgroundModelOptions& options) {
  double agree = 0, clear = 0;
  for (size_t k = 0; k < frames.size(); ++k) {
    const cv::Mat w = clearanceWeight(supports[k], options.clearance);
    for (int y = 0; y < w.rows; ++y)
      for (int x = 0; x < w.cols; ++x) {
        if (w.at<float>(y, x) < 1) continue;
        const cv::Vec3b c = frames[k].at<cv::Vec3b>(y, x);
        const cv::Vec3f b = model.colour.at<cv::Vec3f>(y, x);
        const double d = std::max({std::abs(c[0] - b[0]), std::abs(c[1] - b[1]), std::abs(c[2] - b[2])});
        clear += 1;
        agree += d <= options.tolerance;
      }
  }
  return clear > 0 ? agree / clear : 0;
}

}  // namespace tuv
