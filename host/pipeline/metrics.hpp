#pragma once
// Image-quality measures shared by the stages and `tuv eval` (DESIGN §4).
#include <opencv2/core.hpp>

namespace tuv {

// PSNR in dB over the pixels where mask != 0, on the B, G, R channels of two 8-bit images
// (peak 255). Infinity when they are equal there; NaN when the mask is empty.
double foregroundPsnr(const cv::Mat& a8, const cv::Mat& b8, const cv::Mat& mask);

}  // namespace tuv
