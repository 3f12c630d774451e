#pragma once
// LPIPS, the learned perceptual distance (`tuv eval`'s LPIPS and tLP): a user-supplied model,
// since none ships with TemporalUV.
#include <memory>

#include <opencv2/core.hpp>

#include "host/core/files.hpp"

namespace tuv {

// An LPIPS model file (ONNX with two image inputs in [-1, 1], N x 3 x H x W, and the distance as
// output), loaded with OpenCV's dnn module. Throws InputError naming the file.
class LpipsModel {
 public:
  explicit LpipsModel(const fs::path& file);
  ~LpipsModel();
  double distance(const cv::Mat& a8, const cv::Mat& b8);  // two BGR 8-bit images of one size

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tuv
