#pragma once
// Curves over steps as a picture (log scale), for people: the optimizer's loss and, later,
// training losses.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace tuv {

struct CurveSeries {
  std::string name;
  cv::Scalar colour;                           // BGR, 0..255
  std::vector<std::pair<int, double>> points;  // (step, value); values <= 0 are drawn at the bottom
};

// A 640 x 360 plot of every series on one log axis; the x axis runs to the first series' last step.
cv::Mat plotCurves(const std::vector<CurveSeries>& series, const std::string& title);

}  // namespace tuv
