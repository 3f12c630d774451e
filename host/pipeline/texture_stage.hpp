#pragma once
// `tuv texture`: a frame and its UV map -> a texture atlas (image -> texture splat), alpha =
// coverage (255 filled, 0 hole).
#include "host/common/files.hpp"
#include "host/io/uvmap.hpp"
#include "host/pipeline/frame_input.hpp"
#include "host/warp/warp.hpp"

namespace tuv {

struct TextureParams {
  AtlasLayout atlas = AtlasLayout::densePose(200);
  Sampling sampling = Sampling::Bilinear;
  bool dropOutsideMask = true;  // --compat keeps UVs outside the mask, as the official code does
};

cv::Mat extractTexture(WarpKernels& warp, const FrameInput& frame, const TextureParams& params);

// Atlases on disk: 8-bit PNG, BGRA, alpha = coverage. A 3-channel atlas counts as fully covered.
void writeTexture(const fs::path& path, const cv::Mat& texture);
cv::Mat readTexture(const fs::path& path);  // CV_32FC4; throws InputError
// Fraction of the atlas's texels that are filled.
double textureCoverage(const cv::Mat& texture);

}  // namespace tuv
