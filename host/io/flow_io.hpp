#pragma once
// Optical flow files: the Middlebury .flo format (what cv::readOpticalFlow reads): "PIEH",
// width, height, then (dx, dy) float32 pairs, row-major.
#include <opencv2/core.hpp>

#include "host/core/files.hpp"

namespace tuv {

cv::Mat readFlow(const fs::path& path);                     // CV_32FC2; throws InputError
void writeFlow(const fs::path& path, const cv::Mat& flow);  // atomic

}  // namespace tuv
