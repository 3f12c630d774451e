#pragma once
// Image-quality measures shared by the stages and `tuv eval` (docs/ARCHITECTURE.md, "Metrics").
#include <vector>

#include <opencv2/core.hpp>

#include "host/core/uvmap.hpp"
#include "host/warp/warp.hpp"

namespace tuv {

// Texel drift (docs/ARCHITECTURE.md, "Metrics"): for every pixel x of frame t that has a UV in `a` and can be followed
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
  // The share of the followed pixels whose part changed: how much of the mean is part flicker.
  double partChangeShare() const { return pixels ? double(partChanges) / pixels : 0.0; }
};
class DriftAccumulator {
 public:
  explicit DriftAccumulator(DriftOptions options = {}) : options_(options) {}
  void add(const UvMap& a, const UvMap& b, const cv::Mat& flow, const cv::Mat& occlusion);
  void add(const DriftAccumulator& later);  // what another accumulator saw, after this one's
  DriftStats stats() const;                 // over everything added

 private:
  DriftOptions options_;
  std::vector<float> distances_;
  size_t partChanges_ = 0;
};

// PSNR in dB over the pixels where mask != 0, on the B, G, R channels of two 8-bit images
// (peak 255). Infinity when they are equal there; NaN when the mask is empty.
double foregroundPsnr(const cv::Mat& a8, const cv::Mat& b8, const cv::Mat& mask);

// SSIM (Wang et al. 2004: 11 x 11 Gaussian window, sigma 1.5, K1 0.01, K2 0.03, peak 255) of two
// 8-bit images, the mean over pixels and over the B, G, R channels.
double ssim(const cv::Mat& a8, const cv::Mat& b8);

// tOF (TecoGAN's metrics): Farneback flow (0.5, 3, 15, 3, 5, 1.2, 0) between the grey versions
// of two consecutive output frames and of the two matching reference frames; the mean over
// pixels of the distance between the two flows, in pixels. Any number of channels, 8-bit.
double temporalFlowError(const cv::Mat& outPrev8, const cv::Mat& outCur8, const cv::Mat& refPrev8,
                         const cv::Mat& refCur8);
// Its parts: the flow between two frames, and the mean distance between two flows (so that a
// sequence measured for several variants finds the reference frames' flows once).
cv::Mat tofFlow(const cv::Mat& prev8, const cv::Mat& cur8);
double flowDistance(const cv::Mat& flowA, const cv::Mat& flowB);

// T-diff (the paper's supplement): the motion from frame t to t+1 as the UV maps give it, and
// how well it explains the rendered frames. Through uvPrev and uvCur the pixel coordinates of
// each frame are splatted into the atlas (densified, holes filled), their difference per texel
// is the texel's motion, gathered through uvCur it is v(x) for every pixel of frame t+1; then
// |renderCur(x) - renderPrev(x - v(x))| summed over B, G, R (0..255) and averaged over the
// pixels with a UV in uvCur whose texel both frames saw (a texel only frame t+1 sees has no
// motion: those pixels are counted apart). (The paper sums over pixels; a mean per pixel
// compares across resolutions: multiply by `pixels` for the sum.)
struct TDiff {
  double mean = 0;    // per measured pixel
  size_t pixels = 0;  // measured pixels of frame t+1
  size_t unseen = 0;  // pixels of frame t+1 whose texel frame t did not see
};
TDiff temporalDifference(const UvMap& uvPrev, const UvMap& uvCur, const cv::Mat& renderPrev8, const cv::Mat& renderCur8,
                         const AtlasLayout& atlas);
// The same from each frame's texel pixel positions (what T-diff's motion is made of: each texel's
// pixel position through a UV map, holes filled, and which texels the frame saw), so that a
// sequence computes each frame's once rather than for both of its pairs.
struct TexelPixelPositions {
  cv::Mat positions;  // CV_32FC4 atlas: (x, y, 0, weight)
  cv::Mat seen;       // CV_8UC1 atlas: 255 where the frame's pixels covered the texel
};
// Both are computed on the host, in the kernels' arithmetic (splatSparse, warp.cl's gather):
// a frame covers a small part of the atlas, and the device would handle all of it.
TexelPixelPositions texelPixelPositions(const UvMap& uv, const AtlasLayout& atlas);
TDiff temporalDifference(const TexelPixelPositions& texelsPrev, const TexelPixelPositions& texelsCur,
                         const UvMap& uvCur, const cv::Mat& renderPrev8, const cv::Mat& renderCur8,
                         const AtlasLayout& atlas);
// v(x) of the pixels of `uvCur` (CV_32FC2; 0 without a UV): the texels' motion, current minus
// previous position, looked up bilinearly as warp.cl's gather does, every texel weighing fully.
cv::Mat pixelMotion(const TexelPixelPositions& texelsPrev, const TexelPixelPositions& texelsCur, const UvMap& uvCur,
                    const AtlasLayout& atlas);

}  // namespace tuv
