#pragma once
// The warp kernel family (kernels/warp.cl): its plain C++ reference and the OpenCL runner (the
// family's descriptor, with the work a call does, is host/bench/warp_routine.hpp). Images
// and textures are CV_32FC4 (B, G, R, A) in [0,1]; a texture's alpha is its coverage (1 =
// filled, 0 = hole).
#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/core.hpp>

#include "host/core/uvmap.hpp"
#include "host/runtime/opencl.hpp"
#include "host/runtime/tuning.hpp"

namespace tuv {

enum class Sampling : int {
  Bilinear = 0,  // default: bilinear lookup, normalised bilinear splat
  Nearest = 1,   // nearest texel (rounded); splat averages the pixels on a texel
  Truncate = 2,  // --compat: the official code's int() texel index; splat keeps the last pixel
};

// The build options of kernels/warp.cl (and of the kernel files that include it): the constants
// it shares with the host, the Sampling values among them.
std::string warpBuildOptions();

// The family's tunable launch sizes (host/runtime/tuning.hpp): GATHER_LOCAL and SPLAT_LOCAL,
// the work-group sizes of gather and of the splat kernels.
const TunableFamily& warpTuning();

// Throws when `uv` has a part beyond the atlas's tiles (it would index past the texture).
void checkParts(const UvMap& uv, const AtlasLayout& atlas);

// A texel is a hole unless the pixels splatted into it carry at least this much weight.
constexpr float kMinSplatWeight = 1e-3f;

struct Background {
  const cv::Mat* image = nullptr;             // CV_32FC4 of the image size: copied where no UV
  cv::Scalar color = cv::Scalar(0, 0, 0, 0);  // used when image is null (B, G, R, A in [0,1])
};

// ----------------------------------------------------------------- C++ reference
cv::Mat gatherReference(const UvMap& uv, const cv::Mat& texture, const AtlasLayout& atlas, Sampling s,
                        const Background& bg = {});
cv::Mat splatReference(const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas, Sampling s);

// ----------------------------------------------------------------- on the host, bit for bit
// The bilinear splat as kernels/warp.cl computes it (the same fixed-point sums and float
// operations: the kernel's bits on a CPU device), touching only the texels the pixels land on.
// For a small frame into a large atlas (T-diff's texel positions in `tuv eval`) it is the
// cheaper one: the kernel clears, resolves and reads back the whole atlas.
cv::Mat splatSparse(const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas);

// warp.cl's bilinear footprint of a UV in a tile of `tile` texels, bit for bit (texelPosition,
// then bilinearCorner; positions are never negative, so a cast floors): the top-left texel in
// tile coordinates and the four weights in the kernels' order. The right neighbour is one texel
// on and the lower one a row on, both 0 for a one-texel tile. Its callers build with
// -ffp-contract=off (CMakeLists.txt), as the kernels do.
struct KernelFootprint {
  int x, y;
  float w00, w10, w01, w11;
};
inline KernelFootprint kernelFootprint(cv::Vec2f uv, int tile) {
  const float span = static_cast<float>(tile - 1);
  const int last = std::max(tile - 2, 0);
  const float px = std::fmin(std::fmax(uv[0], 0.0f), 1.0f) * span;
  const float py = (1.0f - std::fmin(std::fmax(uv[1], 0.0f), 1.0f)) * span;
  const int x = std::min(static_cast<int>(px), last), y = std::min(static_cast<int>(py), last);
  const float fx = px - static_cast<float>(x), fy = py - static_cast<float>(y);
  return {x, y, (1.0f - fx) * (1.0f - fy), fx * (1.0f - fy), (1.0f - fx) * fy, fx * fy};
}

// ----------------------------------------------------------------- OpenCL
// One per device and worker: owns its kernels and buffers, grown on demand and reused.
class WarpKernels {
 public:
  explicit WarpKernels(Device& device);

  cv::Mat gather(const UvMap& uv, const cv::Mat& texture, const AtlasLayout& atlas, Sampling s,
                 const Background& bg = {});
  cv::Mat splat(const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas, Sampling s);

  // Device-resident steps, for the benchmarks: upload once, then time the kernels alone.
  void uploadUv(const UvMap& uv);
  void uploadImage(const cv::Mat& image);  // the frame to splat, or the background to gather over
  void uploadTexture(const cv::Mat& texture);
  cl::Event enqueueGather(const AtlasLayout& atlas, Sampling s, const Background& bg);  // -> output
  // -> texture; the resolve's event, and the accumulation's in `accumulate` when given.
  cl::Event enqueueSplat(const AtlasLayout& atlas, Sampling s, cl::Event* accumulate = nullptr);
  cv::Mat downloadOutput();
  cv::Mat downloadTexture(const AtlasLayout& atlas);

 private:
  WarpKernels(Device& device, const TunedValues& tuning);  // warpTuning()'s values
  Device& device_;
  size_t gatherLocal_, splatLocal_;
  cl::Kernel gather_, splatAcc_, splatResolve_, lastAcc_, lastResolve_;
  cl::Buffer part_, uv_, image_, texture_, output_, scratch_, offsets_;
  size_t partBytes_ = 0, uvBytes_ = 0, imageBytes_ = 0, textureBytes_ = 0, outputBytes_ = 0, scratchBytes_ = 0,
         offsetsBytes_ = 0;
  AtlasLayout offsetsFor_{0, 0, 0};  // the layout offsets_ was built for
  cv::Size imageSize_;
  bool accumulatorsClear_ = false;  // scratch_ holds zeroed splat accumulators
  void ensure(cl::Buffer& buffer, size_t& capacity, size_t bytes);
  cl::Buffer& tileOffsets(const AtlasLayout& atlas);  // uploaded once per layout
};

}  // namespace tuv
