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
int apart(const cv::Vec3b& a, const cv::Vec3b& b) {
  return std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(a[2] - b[2])});
}

void modeOfSamples(const std::vector<cv::Vec3b>& c, const std::vector<float>& w, int tolerance, cv::Vec3f& colour,
                   float& weight) {
  const size_t n = c.size();
  float best = 0;
  size_t bestIndex = 0;
  for (size_t k = 0; k < n; ++k) {
    if (w[k] <= 0) continue;
    float score = 0;
    for (size_t j = 0; j < n; ++j) {
      if (apart(c[j], c[k]) <= tolerance) score += w[j];
    }
    score *= w[k];  // a centre near the person is itself less likely background
    if (score > best) best = score, bestIndex = k;
  }
  cv::Vec3f sum(0, 0, 0);
  float total = 0;
  if (best > 0) {
    const cv::Vec3b& centre = c[bestIndex];
    for (size_t j = 0; j < n; ++j) {
      if (apart(c[j], centre) > tolerance || w[j] <= 0) continue;
      sum += cv::Vec3f(c[j][0], c[j][1], c[j][2]) * w[j];
      total += w[j];
    }
  }
  colour = total > 0 ? sum / total : cv::Vec3f(0, 0, 0);
  weight = total;
}

// The clear pixels of one frame (weight 1) and how many of them agree with the model.
std::pair<double, double> agreeingPixels(const BackgroundModel& model, const cv::Mat& frame, const cv::Mat& weight,
                                         int tolerance) {
  double agree = 0, clear = 0;
  for (int y = 0; y < frame.rows; ++y)
    for (int x = 0; x < frame.cols; ++x) {
      if (weight.at<float>(y, x) < 1) continue;
      clear += 1;
      agree += colourDistance(frame.at<cv::Vec3b>(y, x), model.colour.at<cv::Vec3f>(y, x)) <= tolerance;
    }
  return {agree, clear};
}

double agreementOf(const BackgroundModel& model, const std::vector<cv::Mat>& frames,
                   const std::vector<cv::Mat>& weights, int tolerance) {
  double agree = 0, clear = 0;
  for (size_t k = 0; k < frames.size(); ++k) {
    const auto [a, c] = agreeingPixels(model, frames[k], weights[k], tolerance);
    agree += a, clear += c;
  }
  return clear > 0 ? agree / clear : 0;
}
}  // namespace

double frameAgreement(const BackgroundModel& model, const cv::Mat& frame, const cv::Mat& support, double clearance,
                      int tolerance) {
  const auto [agree, clear] = agreeingPixels(model, frame, clearanceWeight(support, clearance), tolerance);
  return clear > 0 ? agree / clear : 1;
}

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
  model.agreement = agreementOf(model, frames, weights, options.tolerance);
  return model;
}

}  // namespace tuv
