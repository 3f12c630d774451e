#include "host/bench/uvopt_routine.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "host/bench/kernel_inputs.hpp"
#include "host/warp/warp.hpp"

namespace tuv::bench {

UvOptInputs UvOptRoutine::randomInputs(uint32_t seed, int w, int h, int tile, int bandRows) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  UvOptInputs r;
  r.problem.atlas = AtlasLayout::densePose(tile);
  r.problem.part = cv::Mat(h, w, CV_8UC1, cv::Scalar(0));
  r.positions = cv::Mat(h, w, CV_64FC2, cv::Scalar(0, 0));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (unit(rng) < 0.1) continue;
      r.problem.part.at<uint8_t>(y, x) = static_cast<uint8_t>(bandRows > 0 ? 1 + y / bandRows : 1 + 3 * y / h);
      r.positions.at<cv::Vec2d>(y, x) = cv::Vec2d(std::floor(1 + (tile - 3) * unit(rng)) + 0.1 + 0.8 * unit(rng),
                                                  std::floor(1 + (tile - 3) * unit(rng)) + 0.1 + 0.8 * unit(rng));
    }
  r.problem.image = randomImage(r.problem.part.size(), rng);
  return r;
}

UvOptInputs UvOptRoutine::benchmarkInputs(cv::Size frame) {
  const AtlasLayout atlas = AtlasLayout::densePose(200);
  const UvMap uv = blockUvMap(frame.width, frame.height);
  const cv::Mat image = gatherReference(uv, patternedAtlas(atlas.tile), atlas, Sampling::Bilinear);
  return {{atlas, image, uv.part}, pixelTilePositions(uv, atlas.tile)};
}

ObjectiveValue UvOptRoutine::run(UvOptimizer& opt, const UvOptInputs& in, const ObjectiveWeights& w,
                                 cv::Mat* gradient) {
  cv::Mat grad32;
  const ObjectiveValue v = opt.evaluate(in.problem, in.positions, w, gradient ? &grad32 : nullptr);
  if (gradient) grad32.convertTo(*gradient, CV_64FC2);
  return v;
}

ObjectiveValue UvOptRoutine::reference(const UvOptInputs& in, const ObjectiveWeights& w, cv::Mat* gradient) {
  return evaluateObjective(in.problem, in.positions, w, gradient);
}

cv::Mat UvOptRoutine::descentMoves(UvOptimizer& opt, const UvOptInputs& in, const ObjectiveWeights& w, int steps,
                                   double rate) {
  OptimizeParams params;
  params.weights = w;
  params.method = OptimizeParams::Method::GradientDescent;
  params.rate = rate;
  params.steps = steps;
  params.lossEvery = 0;
  const int tile = in.problem.atlas.tile;
  // The device starts from float UVs: its moves are measured from where those put the pixels.
  const UvMap start = fromPixelTilePositions(in.positions, in.problem.part, tile);
  const cv::Mat from = pixelTilePositions(start, tile);
  return pixelTilePositions(opt.optimize(in.problem.image, start, in.problem.atlas, params), tile) - from;
}

cv::Mat UvOptRoutine::descentMovesReference(const UvOptInputs& in, const ObjectiveWeights& w, int steps, double rate) {
  const double last = in.problem.atlas.tile - 1;
  cv::Mat p = in.positions.clone();
  for (int k = 0; k < steps; ++k) {
    cv::Mat g;
    evaluateObjective(in.problem, p, w, &g);
    p -= rate * g;
    p.forEach<cv::Vec2d>(
        [&](cv::Vec2d& q, const int*) { q = cv::Vec2d(std::clamp(q[0], 0.0, last), std::clamp(q[1], 0.0, last)); });
  }
  return p - in.positions;
}

std::vector<cv::Mat> UvOptRoutine::adamPositions(UvOptimizer& opt, const UvOptInputs& in, const ObjectiveWeights& w,
                                                 int steps, double rate) {
  const int tile = in.problem.atlas.tile;
  const UvMap start = fromPixelTilePositions(in.positions, in.problem.part, tile);
  std::vector<cv::Mat> after{pixelTilePositions(start, tile)};
  OptimizeParams params;
  params.weights = w;
  params.rate = rate;
  params.lossEvery = 0;
  for (int k = 1; k <= steps; ++k) {
    params.steps = k;  // every run starts afresh (zero moments) from the same UVs
    after.push_back(pixelTilePositions(opt.optimize(in.problem.image, start, in.problem.atlas, params), tile));
  }
  return after;
}

cv::Mat UvOptRoutine::adamStepReference(const cv::Mat& positions, const cv::Mat& gradient, const cv::Mat& part,
                                        int tile, int t, double rate, cv::Mat& m, cv::Mat& v) {
  const double b1 = OptimizeParams::kAdamBeta1, b2 = OptimizeParams::kAdamBeta2;
  const double c1 = 1 - std::pow(b1, t), c2 = 1 - std::pow(b2, t), last = tile - 1;
  if (m.empty()) m = cv::Mat::zeros(positions.size(), CV_64FC2), v = cv::Mat::zeros(positions.size(), CV_64FC2);
  cv::Mat p = positions.clone();
  for (int y = 0; y < p.rows; ++y)
    for (int x = 0; x < p.cols; ++x) {
      if (!part.at<uint8_t>(y, x)) continue;
      for (int c = 0; c < 2; ++c) {
        const double g = gradient.at<cv::Vec2d>(y, x)[c];
        double& mj = m.at<cv::Vec2d>(y, x)[c];
        double& vj = v.at<cv::Vec2d>(y, x)[c];
        mj = b1 * mj + (1 - b1) * g;
        vj = b2 * vj + (1 - b2) * g * g;
        double& q = p.at<cv::Vec2d>(y, x)[c];
        q = std::clamp(q - rate * (mj / c1) / (std::sqrt(vj / c2) + OptimizeParams::kAdamEpsilon), 0.0, last);
      }
    }
  return p;
}

void UvOptRoutine::load(UvOptimizer& opt, const UvOptInputs& in, const OptimizeParams& params) {
  opt.load(in.problem, in.positions, params.weights);
}

void UvOptRoutine::enqueueStep(UvOptimizer& opt, const OptimizeParams& params, int t) { opt.enqueueStep(params, t); }

namespace {
// The atlas texels the foreground's bilinear footprints reach: the texture and adjoint passes
// write each once.
double touchedTexels(const UvOptInputs& in) {
  const AtlasLayout& atlas = in.problem.atlas;
  cv::Mat touched(atlas.size(), CV_8UC1, cv::Scalar(0));
  const double last = atlas.tile - 1;
  for (int y = 0; y < in.problem.part.rows; ++y)
    for (int x = 0; x < in.problem.part.cols; ++x) {
      const int k = in.problem.part.at<uint8_t>(y, x);
      if (!k) continue;
      const cv::Vec2d p = in.positions.at<cv::Vec2d>(y, x);
      const int x0 = std::min(static_cast<int>(std::clamp(p[0], 0.0, last)), atlas.tile - 2);
      const int y0 = std::min(static_cast<int>(std::clamp(p[1], 0.0, last)), atlas.tile - 2);
      const cv::Rect r = atlas.tileRect(k);
      touched(cv::Rect(r.x + x0, r.y + y0, 2, 2)).setTo(1);
    }
  return cv::countNonZero(touched);
}
}  // namespace

double UvOptRoutine::bytesPerStep(const UvOptInputs& in) {
  // Each buffer a pass reads or writes, once (caches ignored), per pixel, counting one bin a
  // pixel: bin count (part, position, 4 bins and places, the bins read again: 57 B), scatter
  // (bins, places, start, index: 40), texture (index, position, colour: 28), adjoint (index,
  // position, colour, 4 texels for the residual: 92), image gradient (part, position, colour, 4
  // texels and adjoints, gradient: 153), smoothness (terms, positions, gradient both ways: 26),
  // Adam (gradient, m and v both ways, position both ways, part: 57).
  const double pixels = in.problem.part.total();
  const double perPixel = 57 + 40 + 28 + 92 + 153 + 26 + 57;
  // Per texel reached: the texture pass writes (T, D), the adjoint pass reads T and writes A.
  return pixels * perPixel + touchedTexels(in) * (16 + 16 + 16);
}

double UvOptRoutine::flopsPerStep(const UvOptInputs& in) {
  // Counted from the kernels per foreground pixel: bins (10), texture sums (4 texels x 4
  // quantities x 2 and the fixed-point conversion: 40), adjoint (the residual: 29, and its sums:
  // 40), image gradient (the residual again: 29, 4 texels x 14 + 8: 64), smoothness stencils (2
  // coordinates x 14 terms x 5: 140), Adam (2 coordinates x 12: 24).
  return static_cast<double>(cv::countNonZero(in.problem.part)) * (10 + 40 + 29 + 40 + 29 + 64 + 140 + 24);
}

}  // namespace tuv::bench
