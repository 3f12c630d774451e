#pragma once
// The synthetic scene's constant atlas: each tile (and each garment or hair region) has its own
// structured pattern, so that optical flow and patch matching have something to hold on to.
#include <cstdint>

#include <opencv2/core.hpp>

#include "host/core/uvmap.hpp"

namespace tuv {

cv::Mat synthTexture(const AtlasLayout& atlas, uint64_t seed);  // CV_32FC4

}  // namespace tuv
