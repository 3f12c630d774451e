#include "host/metrics/lpips.hpp"

#include <cmath>
#include <string>

#include <opencv2/dnn.hpp>

#include "host/core/errors.hpp"

namespace tuv {

struct LpipsModel::Impl {
  cv::dnn::Net net;
  std::string file;
};

LpipsModel::LpipsModel(const fs::path& file) : impl_(std::make_unique<Impl>()) {
  impl_->file = file.string();
  try {
    impl_->net = cv::dnn::readNetFromONNX(file.string());
  } catch (const cv::Exception& e) {
    throw InputError(file.string(), "not an ONNX model OpenCV can load: " + std::string(e.err));
  }
}
LpipsModel::~LpipsModel() = default;

double LpipsModel::distance(const cv::Mat& a8, const cv::Mat& b8) {
  // RGB in [-1, 1], as the lpips package expects; inputs named in0 and in1 (docs/DEVELOPING.md, "`tuv eval`").
  auto blob = [](const cv::Mat& m) { return cv::dnn::blobFromImage(m, 1.0 / 127.5, {}, cv::Scalar::all(127.5), true); };
  impl_->net.setInput(blob(a8), "in0");
  impl_->net.setInput(blob(b8), "in1");
  const double d = cv::mean(impl_->net.forward())[0];
  if (!std::isfinite(d))
    throw InputError(impl_->file,
                     "the model gave " + std::to_string(d) +
                         " (OpenCV's ONNX importer mis-runs some reductions: see docs/DEVELOPING.md's export recipe)");
  return d;
}

}  // namespace tuv
