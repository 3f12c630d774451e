#pragma once
// The objective of UV optimization (paper §4.2, supplement §B; P^o), in its plain C++
// reference form: the definition the OpenCL kernels (kernels/uvopt.cl, run by
// host/optimize/optimizer.cpp) must match, and the analytic gradient that the
// finite-difference tests check.
//
// Unknowns: each foreground pixel's continuous texel position p = (X, Y) inside its part's tile
// (X = U (N-1), Y = (1 - V)(N-1)); parts stay fixed. With bilinear weights w(x, t) of pixel x on
// its four texels t (the warp kernels' footprint):
//   T(t) = sum_y w(y,t) I(y) / sum_y w(y,t)     the frame splatted through p itself
//   R(x) = sum_t w(x,t) T(t)                    the frame rebuilt through p
//   L = image + first + second, where
//   image  = 255^2 mean over foreground pixels and channels of (R - I)^2   (official scale)
//   first  = alpha1 (mean over x-neighbour pairs of |p(x+1) - p(x)|^2 + the same in y)
//   second = alpha2 (mean |p_xx|^2 + 2 mean |p_xy|^2 + mean |p_yy|^2)
// with differences taken only between pixels of the same part. The image term depends on p
// through both the lookup and the texture.
#include <opencv2/core.hpp>

#include "host/core/uvmap.hpp"

namespace tuv {

struct ObjectiveWeights {
  double image = 1;  // 0 switches the image term off
  double alpha1 = 100;
  double alpha2 = 10;
};

struct ObjectiveValue {
  double image = 0, first = 0, second = 0;
  double total() const { return image + first + second; }
};

struct UvProblem {
  AtlasLayout atlas;
  cv::Mat image;  // CV_32FC4 in [0,1] (B, G, R used)
  cv::Mat part;   // CV_8UC1, 0 = not optimised
};

// Same nonzero part at (y0, x0) and (y1, x1), the latter inside the map: where differences count.
bool samePart(const cv::Mat& part, int y0, int x0, int y1, int x1);

// How many terms each smoothness mean runs over: same-part pairs along x and y, triples
// centred along x and y, and 2 x 2 quads.
struct SmoothnessCounts {
  size_t pairs[2] = {0, 0}, triples[2] = {0, 0}, quads = 0, foreground = 0;
};
SmoothnessCounts countSmoothnessTerms(const cv::Mat& part);

// Per valid pixel of a UV map, the texel position (CV_64FC2) its UV points at inside its part's tile, and back.
cv::Mat pixelTilePositions(const UvMap& uv, int tile);
UvMap fromPixelTilePositions(const cv::Mat& positions, const cv::Mat& part, int tile);

// L at `positions` (CV_64FC2, texel positions; pixels with part 0 ignored); with `gradient`
// (CV_64FC2, same size) also dL/dp.
ObjectiveValue evaluateObjective(const UvProblem& problem, const cv::Mat& positions, const ObjectiveWeights& weights,
                                 cv::Mat* gradient = nullptr);

}  // namespace tuv
