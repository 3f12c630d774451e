#include "host/pipeline/texture_stage.hpp"

#include <opencv2/imgcodecs.hpp>

#include "host/common/errors.hpp"
#include "host/io/frames.hpp"
#include "host/io/image_file.hpp"

namespace tuv {

cv::Mat extractTexture(WarpKernels& warp, const FrameInput& frame, const TextureParams& params) {
  return warp.splat(frame.image, frame.uv, params.atlas, params.sampling);
}

void writeTexture(const fs::path& path, const cv::Mat& texture) {
  cv::Mat out = toBgra8(texture);
  // Coverage is binary: a texel that got any accepted weight is filled.
  cv::Mat alpha;
  cv::extractChannel(texture, alpha, 3);
  cv::insertChannel(alpha > 0, out, 3);
  writeImageAtomic(path, out);
}

cv::Mat readTexture(const fs::path& path) {
  const cv::Mat img = readImage(path);
  if (img.depth() != CV_8U || (img.channels() != 3 && img.channels() != 4))
    throw InputError(path.string(), "a texture atlas must be an 8-bit BGR or BGRA image");
  cv::Mat t = toFloat4(img);
  if (img.channels() == 4) {
    cv::Mat alpha;
    cv::extractChannel(img, alpha, 3);
    cv::Mat a;
    cv::Mat(alpha > 0).convertTo(a, CV_32F, 1.0 / 255.0);
    cv::insertChannel(a, t, 3);
  }
  return t;
}

double textureCoverage(const cv::Mat& texture) {
  cv::Mat alpha;
  cv::extractChannel(texture, alpha, 3);
  return static_cast<double>(cv::countNonZero(alpha > 0)) / static_cast<double>(alpha.total());
}

}  // namespace tuv
