#pragma once
// `tuv texture`: a frame and its UV map -> a texture atlas (image -> texture splat). Alpha is
// the hole mask: 255 where the frame's pixels landed, 0 for a hole, and kFilledAlpha (about one
// half) where --fill-holes interpolated a colour. Rendering treats alpha as a texel's weight.
#include <vector>

#include "host/core/files.hpp"
#include "host/core/uvmap.hpp"
#include "host/io/frame_input.hpp"
#include "host/warp/warp.hpp"

namespace tuv {

struct TextureParams {
  AtlasLayout atlas = AtlasLayout::densePose(200);
  Sampling sampling = Sampling::Bilinear;
  bool dropOutsideMask = true;  // --compat keeps UVs outside the mask, as the official code does
  bool fillHoles = false;       // fill every hole from the texels around it, inside its tile
};

constexpr float kFilledAlpha = 128.0f / 255.0f;

// Push-pull hole filling, tile by tile (colours never cross a tile edge): a pyramid of
// coverage-weighted averages is built down to one texel, then each level's holes are filled from
// the level above. Filled texels get alpha kFilledAlpha; measured texels are left untouched.
// A low-resolution frame splatted into a large atlas leaves most texels empty between its
// pixels, so a render through another frame's UVs needs this.
void fillHoles(cv::Mat& texture, const AtlasLayout& atlas);
// The same for the tiles of the parts `parts` lists (the others have nothing to fill from, or
// are not wanted), each filled exactly as fillHoles fills it.
void fillHoles(cv::Mat& texture, const AtlasLayout& atlas, const std::vector<int>& parts);

cv::Mat extractTexture(WarpKernels& warp, const FrameInput& frame, const TextureParams& params);

// A frame splatted into the atlas and densified: a frame smaller than the atlas leaves most
// texels between its splatted pixels empty, which neither optical flow nor patch matching can
// use. Every pair of triangles between four neighbouring pixels of one part is rasterised into
// the atlas, and the texels it covers that the splat missed take the interpolated value (the
// official code's "random sampling" densification, done exactly). Triangles much longer than
// the frame's typical pixel footprint (folds, seams) are skipped. Alpha 1 = covered, 0 = hole.
// `image` may hold any values (colours, pixel coordinates): they are interpolated as they are.
cv::Mat denseTexture(WarpKernels& warp, const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas);
void densifyTexture(cv::Mat& texture, const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas);

// Atlases on disk: 8-bit PNG, BGRA, alpha = coverage. A 3-channel atlas counts as fully covered.
void writeTexture(const fs::path& path, const cv::Mat& texture);
cv::Mat readTexture(const fs::path& path);  // CV_32FC4; throws InputError
// Fraction of the atlas's texels that hold measured colour (alpha 1).
double textureCoverage(const cv::Mat& texture);

}  // namespace tuv
