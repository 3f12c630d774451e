#pragma once
// The UV-optimization kernel family's descriptor (kernels/uvopt.cl, host/optimize), after
// CLBlast's test/routines: how its inputs are made, the device runs of its objective and
// gradient passes and of its steps, the C++ reference (host/optimize/objective.cpp) with the
// tolerances the two must meet, and the bytes and flops of one step. The tests
// (tests/optimize/test_optimize.cpp) and `tuv bench` (host/bench/cases.cpp) both go through it.
#include <cstdint>

#include <opencv2/core.hpp>

#include "host/optimize/objective.hpp"
#include "host/optimize/optimizer.hpp"

namespace tuv::bench {

struct UvOptInputs {
  UvProblem problem;
  cv::Mat positions;  // CV_64FC2 texel positions (0 at background pixels)
};

struct UvOptRoutine {
  // Random: width x height pixels, parts in bands (of `bandRows` rows; 0: three equal bands),
  // about 10% holes, several pixels a texel
  // (tiles of `tile` texels), positions away from texel edges and tile borders (the bilinear
  // weights are only piecewise smooth). Benchmark: the block UV map (every pixel foreground)
  // over a 200-texel atlas, the frame gathered from the patterned atlas.
  static UvOptInputs randomInputs(uint32_t seed, int width = 24, int height = 18, int tile = 10, int bandRows = 0);
  static UvOptInputs benchmarkInputs(cv::Size frame);

  // The objective and its gradient (CV_64FC2 when asked for) at the inputs' positions: on the
  // device (all the passes of one step but the update, then the loss), and the reference.
  static ObjectiveValue run(UvOptimizer& opt, const UvOptInputs& in, const ObjectiveWeights& w, cv::Mat* gradient);
  static ObjectiveValue reference(const UvOptInputs& in, const ObjectiveWeights& w, cv::Mat* gradient);
  // How close they must be: each term relatively (with a margin near 0), and the gradient in
  // relative L2 norm.
  static constexpr double kTermEpsilon = 1e-4, kTermMargin = 1e-6, kGradientError = 1e-4;

  // `steps` plain descent steps at `rate`: the moves (CV_64FC2) from the starting positions,
  // on the device (through UvOptimizer::optimize, from the UV map the positions give) and on
  // the reference. The largest difference allowed, in texels:
  static cv::Mat descentMoves(UvOptimizer& opt, const UvOptInputs& in, const ObjectiveWeights& w, int steps,
                              double rate);
  static cv::Mat descentMovesReference(const UvOptInputs& in, const ObjectiveWeights& w, int steps, double rate);
  static constexpr double kMoveError = 1e-5;

  // The Adam update (uvopt_adam) against its reference: the device's positions after each of
  // `steps` Adam steps at `rate` (CV_64FC2, from optimize), and the reference update of
  // step t (from 1) in double, applied to `positions` with the device's own gradient there
  // (so only the update is compared); m and v are the moments, zero before step 1.
  static std::vector<cv::Mat> adamPositions(UvOptimizer& opt, const UvOptInputs& in, const ObjectiveWeights& w,
                                            int steps, double rate);
  static cv::Mat adamStepReference(const cv::Mat& positions, const cv::Mat& gradient, const cv::Mat& part, int tile,
                                   int t, double rate, cv::Mat& m, cv::Mat& v);

  // For the benchmarks: the inputs loaded once, then step t (from 1) of `params` enqueued alone.
  static void load(UvOptimizer& opt, const UvOptInputs& in, const OptimizeParams& params);
  static void enqueueStep(UvOptimizer& opt, const OptimizeParams& params, int t);
  // Work of one step (with the Adam update): bytes read and written, floating-point operations.
  static double bytesPerStep(const UvOptInputs& in);
  static double flopsPerStep(const UvOptInputs& in);
};

}  // namespace tuv::bench
