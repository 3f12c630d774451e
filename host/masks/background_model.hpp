#pragma once
// A static camera's view without the person, learned from the clip itself: for each pixel, the
// colour it shows most often while the person is away from it. Where the person never leaves a
// pixel, the model does not know the background there (weight 0) and the mask falls back on the
// DensePose support and the outline's smoothness (host/masks/person_mask.hpp).
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>

namespace tuv {

struct BackgroundModel {
  cv::Mat colour;  // CV_32FC3 (BGR, 0..255)
  cv::Mat weight;  // CV_32F: the evidence behind `colour`, in frames clear of the person (0: unknown)
  // The fraction of the frames' clear pixels (those at full clearance from their support) whose
  // colour agrees with the model: near 1 for a camera that does not move, low for one that pans
  // or shakes, where `colour` is a blur of several views.
  double agreement = 0;
  bool empty() const { return colour.empty(); }
};

// Samples a frame gives the model count by how far the pixel is from the frame's DensePose
// support: nothing on it, fully from `clearance` pixels away (where no skirt or hair reaches).
// Two samples agree when every channel is within `tolerance`.
struct BackgroundModelOptions {
  double clearance = 16;
  int tolerance = 12;
};

// The least share of the clear background that must agree with the model for it to hold: 0.97
// to 1.00 on the still and vtest composites, 0.48 for a camera panning 1 px a frame. For the
// clip (BackgroundModel::agreement) and for each frame (a scene that changes, a fade from black).
constexpr double kStillAgreement = 0.8;

// `frames`: CV_8UC3; `supports`: CV_8UC1, nonzero where the raw IUV has a body part. All of one
// size. A frame with an empty support (nobody in the picture) is background everywhere.
BackgroundModel buildBackgroundModel(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& supports,
                                     const BackgroundModelOptions& options);

// The share of one frame's pixels at `clearance` or more from its support whose colour agrees
// with the model (within `tolerance`); 1 when there are none.
double frameAgreement(const BackgroundModel& model, const cv::Mat& frame, const cv::Mat& support, double clearance,
                      int tolerance);

// How far apart a frame's colour and the model's are: the largest channel difference (0..255).
inline float colourDistance(const cv::Vec3b& c, const cv::Vec3f& b) {
  return std::max({std::abs(c[0] - b[0]), std::abs(c[1] - b[1]), std::abs(c[2] - b[2])});
}

// How much a pixel of `support` counts as a background sample: 0 on the support, rising to 1 at
// `clearance` pixels from it (CV_32F).
cv::Mat clearanceWeight(const cv::Mat& support, double clearance);

}  // namespace tuv
