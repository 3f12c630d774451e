#pragma once
// `tuv render`: a UV map and a texture atlas -> a frame (texture -> image gather), with the
// background and per-part overrides the try-on use needs.
#include <string>
#include <vector>

#include "host/core/uvmap.hpp"
#include "host/io/frame_input.hpp"
#include "host/warp/warp.hpp"

namespace tuv {

struct RenderParams {
  AtlasLayout atlas = AtlasLayout::densePose(200);
  Sampling sampling = Sampling::Bilinear;
  // Where there is no UV: "frames" (the input frame, needs one), "white", "black", "transparent".
  std::string background = "black";
  // Parts taken from each frame's own texture (e.g. head and hands in try-on); needs frames.
  std::vector<int> keepParts;
};

// Part names accepted by --keep-parts, besides plain numbers: torso, hands, feet, upper-legs,
// lower-legs, upper-arms, lower-arms, head, and the left-/right- variants of limbs.
std::vector<int> parsePartList(const std::string& list);  // throws UsageError

// Renders `uv` from `texture`. `frame` (may be null) supplies the background image and the
// frame's own texture for keepParts.
cv::Mat renderFrame(WarpKernels& warp, const UvMap& uv, const cv::Mat& texture, const RenderParams& params,
                    const FrameInput* frame);

// Try-on's pixels that show the driving frame as it is (CV_8UC1, 255 = kept), from `driving`
// (CV_8UC1, the driving raw DensePose's part map) and `dressed` (the rendered UVs' part map):
// those whose driving part is one of `keep`, so the face the driving video's detector found is
// kept even where the rendered UVs' head part falls short. With the head kept, its hair too:
// DensePose gives the hair no part, so the pixels the rendering dresses, where `driving` has no
// part, within one head height of the driving head (its largest region of head pixels).
cv::Mat drivingKeptPixels(const cv::Mat& driving, const cv::Mat& dressed, const std::vector<int>& keep);

}  // namespace tuv
