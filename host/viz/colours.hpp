#pragma once
// Colours for pictures people look at: UV maps, per-part hues, error maps.
#include <opencv2/core.hpp>

#include "host/core/uvmap.hpp"

namespace tuv {

// A smooth colour wheel: hue in [0,1), saturation and value in [0,1]; BGR in [0,1].
cv::Vec3d hueColour(double hue, double sat, double val);

// A UV map as colours: hue from the part, brightness and saturation from U and V; black where
// there is no UV. CV_8UC3.
cv::Mat iuvColours(const UvMap& uv);

// |a - b| of two BGR8 images, x4, as an inferno heat map (CV_8UC3).
cv::Mat errorColours(const cv::Mat& a8, const cv::Mat& b8);

}  // namespace tuv
