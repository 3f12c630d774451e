#pragma once
// Extension step 2: part labels for the foreground pixels that raw UVs do not cover, grown
// front by front (one ring of 8-neighbours at a time) from the labelled pixels.
#include <vector>

#include <opencv2/core.hpp>

namespace tuv {

// Parts that may grow into uncovered foreground (loose clothing and hair continue them).
bool partMayGrow(int part);
// Any part may grow (SMPL-style single chart, and the second pass over what is left).
bool anyPartMayGrow(int part);

// Grows part labels from the labelled pixels into the unlabelled ones of the mask, one front
// (one ring of 8-neighbours) at a time; each new pixel takes the most common part among its
// labelled neighbours that `allowed` accepts (ties: the lower part number), or the user's label.
// Appends the fronts, in order, to `fronts`.
void growLabels(cv::Mat& part, const cv::Mat& mask, const cv::Mat& userLabels, bool (*allowed)(int),
                std::vector<std::vector<cv::Point>>& fronts);

}  // namespace tuv
