#pragma once
#include <opencv2/core.hpp>

#include "host/core/uvmap.hpp"

namespace tuv {

// An atlas of coloured grid lines, one colour per part, for re-texturing (the embedded default
// of `tuv run`'s re-textured video): lines about a pixel wide at 3-5 texels per pixel. CV_32FC4.
cv::Mat gridAtlas(const AtlasLayout& atlas);

}  // namespace tuv
