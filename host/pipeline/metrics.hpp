#pragma once
// Image-quality measures shared by the stages and `tuv eval` (DESIGN §4).
#include <vector>

#include <opencv2/core.hpp>

#include "host/io/uvmap.hpp"

namespace tuv {

// Texel drift (DESIGN §4): for every pixel x of frame t that has a UV in `a` and can be followed
// into frame t+1 (occlusion == 0), the distance in texels of a tile of `tile` texels between
// UV_t(x) and UV_{t+1}(x + flow(x)). The second map is sampled bilinearly over the (up to four)
// pixels around x + flow(x) that carry x's part, renormalised. When none does (the part changed
// or there is no UV there) the pixel counts `partPenalty` texels and is counted in partChanges.
// Measured inside tiles, it does not depend on where the tiles sit in the atlas.
struct DriftOptions {
  int tile = 200;
  double partPenalty = 20;  // texels: a tenth of the default tile
};
struct DriftStats {
  double mean = 0, p95 = 0;
  size_t pixels = 0, partChanges = 0;
};
class DriftAccumulator {
 public:
  explicit DriftAccumulator(DriftOptions options = {}) : options_(options) {}
  void add(const UvMap& a, const UvMap& b, const cv::Mat& flow, const cv::Mat& occlusion);
  DriftStats stats() const;  // over everything added

 private:
  DriftOptions options_;
  std::vector<float> distances_;
  size_t partChanges_ = 0;
};

// PSNR in dB over the pixels where mask != 0, on the B, G, R channels of two 8-bit images
// (peak 255). Infinity when they are equal there; NaN when the mask is empty.
double foregroundPsnr(const cv::Mat& a8, const cv::Mat& b8, const cv::Mat& mask);

}  // namespace tuv
