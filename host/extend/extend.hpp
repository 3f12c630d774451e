#pragma once
// `tuv extend` (paper §4.1, supplement §A; P^e): raw DensePose/SMPL UVs stop at the body
// outline. Extension gives every foreground pixel (skirt, hair, sleeves) a part and a UV:
//   1. clean-up: raw UVs outside the mask are dropped;
//   2. labelling: uncovered foreground pixels take the part of the geodesically nearest labelled
//      pixels inside the mask, front by front from the body outward (majority of the labelled
//      8-neighbours). Only parts that loose clothing or hair continue may grow: torso, arms
//      (sleeves), legs (skirts, trousers) and head (hair); hands and feet grow only into what no
//      other part reaches. A user label map overrides the automatic labels.
//   3. linear extrapolation: each new pixel's first UV is a least-squares affine fit of
//      position -> UV over same-part pixels that have UVs (3x3 window, widened when too few);
//   4. mass-spring equilibrium (solvers/mass_spring.hpp): springs to the same-part pixels with
//      UVs in a window around the pixel, rest lengths = image distance x the local texel-per-pixel
//      scale of the raw map (area preserving); push, then pull; the result is kept in its tile.
// Fronts are processed in order; the points of one front are independent and solved in
// parallel, so the output does not depend on the number of threads.
#include <opencv2/core.hpp>

#include "host/core/params.hpp"
#include "host/core/uvmap.hpp"

namespace tuv {

struct ExtendParams {
  int tile = 200;            // atlas tile size N: springs live in texels
  int window = 40;           // spring window, pixels (the paper's 40 x 40)
  int stride = 2;            // springs to every stride-th pixel of the window (plus the 3x3 ring)
  bool singleChart = false;  // SMPL-style UVs: one chart, part 1, no labelling
  int maxIterations = 50;    // per solve
  // After its solve, a point that lands on a texel already used (by a raw pixel or an earlier
  // point) moves to the nearest free texel of its tile within this radius: room is opened at
  // the outline instead of piling new pixels onto the body's texels. 0 = off.
  int freeTexelRadius = 16;

  // The parameters users set (`tuv extend`, `extend.*`); the tile is declared by the atlas.
  void declare(ParamTable& table);
};

struct ExtendStats {
  double coverageBefore = 0, coverageAfter = 0;  // fraction of the mask with a UV
  size_t pointsAdded = 0;
  size_t movedToFreeTexels = 0;
  int fronts = 0;
  double meanIterations = 0;
  int maxIterations = 0;
  size_t springTerms = 0;              // the solves' springs times their iterations: the work of step 4
  double meanForce = 0, maxForce = 0;  // |sum of spring forces| at the solutions, texels
  double labelSeconds = 0, extrapolateSeconds = 0, solveSeconds = 0;
};

// Extends `raw` (any UVs outside `mask` are dropped first) to every pixel of `mask`
// reachable inside it from a UV. `labels` (CV_8UC1, may be empty): a user part map, nonzero
// entries override the automatic labels. Throws Error when no UV lies inside the mask.
UvMap extendUv(const UvMap& raw, const cv::Mat& mask, const cv::Mat& labels, const ExtendParams& params,
               ExtendStats* stats = nullptr);

}  // namespace tuv
