#pragma once
// One frame's person mask from the frame, its DensePose support and the clip's background model
// (host/masks/background_model.hpp): a graph cut (OpenCV's GCGraph, the solver behind
// cv::grabCut) whose data term is the colour distance to the background model where the model
// knows the background, and the support where it does not, and whose smoothness term follows
// the frame's colour edges. The support alone is not the silhouette: a skirt or hair flares past
// it, and DensePose bleeds a little past the body's edge, in a thin band only: deeper inside the
// support the person is certain. A frame that disagrees with the model is cut without it, and
// where the scene moves beside the person the colours must agree with the model.
#include <opencv2/core.hpp>

#include "host/core/mask_params.hpp"
#include "host/masks/background_model.hpp"

namespace tuv {

// The support's height in pixels (the rows it spans); 0 when empty.
int supportHeight(const cv::Mat& support);

// CV_8UC1, 255 = person. `frame` CV_8UC3, `support` CV_8UC1 (nonzero = a body part), `model`
// of the same size (or empty: no background model, as for a moving camera). `height`: the
// person's height in pixels, which sets the reach beyond the support (the support's own
// height when 0). An empty support gives an empty mask.
cv::Mat segmentPerson(const cv::Mat& frame, const cv::Mat& support, const BackgroundModel& model,
                      const PersonMaskParams& params, int height = 0);

}  // namespace tuv
