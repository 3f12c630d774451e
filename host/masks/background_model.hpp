#pragma once
// A static camera's view without the person, learned from the clip itself: for each pixel, the
// colour it shows most often while the person is away from it. Where the person never leaves a
// pixel, the model does not know the background there (weight 0) and the mask falls back on the
// DensePose support and the outline's smoothness (host/masks/person_mask.hpp).
#include <vector>

#include <opencv2/core.hpp>

namespace tuv {

struct BackgroundModel {
  cv::Mat colour;  // CV_32FC3 (BGR, 0..255)
  cv::Mat weight;  // CV_32F: the evidence behind `colour`, in frames clear of the person (0: unknown)
  bool empty() const { return colour.empty(); }
};

// Samples a frame gives the model count by how far the pixel is from the frame's DensePose
// support: nothing on it, fully from `clearance` pixels away (where no skirt or hair reaches).
// Two samples agree when every channel is within `tolerance`.
struct BackgroundModelOptions {
  double clearance = 16;
  int tolerance = 12;
};

// `frames`: CV_8UC3; `supports`: CV_8UC1, nonzero where the raw IUV has a body part. All of one
// size. A frame with an empty support (nobody in the picture) is background everywhere.
BackgroundModel buildBackgroundModel(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& supports,
                                     const BackgroundModelOptions& options);

// The fraction of the frames' clear pixels (those at full clearance from their support) whose
// colour agrees with the model: near 1 for a camera that does not move, low for one that pans or
// shakes, where the model's "background" is a blur of several views.
double backgroundAgreement(const BackgroundModel& model, const std::vector<cv::Mat>& frames,
                           const std::vector<cv::Mat>& supports, const BackgroundModelOptions& options);

// How much a pixel of `support` counts as a background sample: 0 on the support, rising to 1 at
// `clearance` pixels from it (CV_32F).
cv::Mat clearanceWeight(const cv::Mat& support, double clearance);

}  // namespace tuv
