// The UV-optimization objective: analytic gradient against central finite differences.
#include <catch2/catch.hpp>

#include "host/bench/uvopt_routine.hpp"
#include "host/optimize/objective.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
using bench::UvOptInputs;
using bench::UvOptRoutine;

// A small random problem: 3 parts in bands of 4 rows, many pixels per texel (so the splatted
// texture really depends on several of them), positions away from texel edges and tile borders.
UvOptInputs randomProblem(uint32_t seed) { return UvOptRoutine::randomInputs(seed, 12, 10, 8, 4); }

double relativeError(const cv::Mat& analytic, const cv::Mat& numeric) {
  return cv::norm(analytic, numeric, cv::NORM_L2) / std::max(cv::norm(numeric, cv::NORM_L2), 1e-12);
}

cv::Mat finiteDifferences(const UvOptInputs& r, const ObjectiveWeights& w) {
  cv::Mat g(r.positions.size(), CV_64FC2, cv::Scalar(0, 0));
  const double h = 1e-6;
  cv::Mat p = r.positions.clone();
  for (int y = 0; y < p.rows; ++y)
    for (int x = 0; x < p.cols; ++x)
      for (int c = 0; c < 2; ++c) {
        if (!r.problem.part.at<uint8_t>(y, x)) continue;
        double& v = p.at<cv::Vec2d>(y, x)[c];
        const double keep = v;
        v = keep + h;
        const double up = evaluateObjective(r.problem, p, w).total();
        v = keep - h;
        const double down = evaluateObjective(r.problem, p, w).total();
        v = keep;
        g.at<cv::Vec2d>(y, x)[c] = (up - down) / (2 * h);
      }
  return g;
}
}  // namespace

TEST_CASE("the objective's analytic gradient matches central finite differences, term by term",
          "[optimize][gradient]") {
  for (uint32_t seed : {1u, 2u, 3u}) {
    const UvOptInputs r = randomProblem(seed);
    const ObjectiveWeights imageOnly{1, 0, 0}, firstOnly{0, 100, 0}, secondOnly{0, 0, 10}, all{1, 100, 10};
    for (const auto& [name, w] : {std::pair{"image", imageOnly}, std::pair{"first order", firstOnly},
                                  std::pair{"second order", secondOnly}, std::pair{"together", all}}) {
      cv::Mat analytic;
      const ObjectiveValue v = evaluateObjective(r.problem, r.positions, w, &analytic);
      const double err = relativeError(analytic, finiteDifferences(r, w));
      INFO("seed " << seed << ", " << name << ": L = " << v.total() << ", relative error " << err);
      CHECK(v.total() > 0);
      CHECK(err <= 1e-3);
    }
  }
}

TEST_CASE("the image term vanishes for a one-to-one map of a texture, and grows when pixels collide", "[optimize]") {
  // Each pixel on its own texel centre: splat then gather gives the frame back exactly.
  UvProblem p;
  p.atlas = AtlasLayout::densePose(8);
  p.part = cv::Mat(8, 8, CV_8UC1, cv::Scalar(1));
  std::mt19937 rng(9);
  p.image = randomImage(p.part.size(), rng);
  cv::Mat pos(8, 8, CV_64FC2);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) pos.at<cv::Vec2d>(y, x) = cv::Vec2d(x, y);
  CHECK(evaluateObjective(p, pos, {1, 0, 0}).image == Approx(0).margin(1e-9));
  pos.at<cv::Vec2d>(3, 3) = cv::Vec2d(4, 3);  // two pixels on one texel
  CHECK(evaluateObjective(p, pos, {1, 0, 0}).image > 1);
  // Unit slope everywhere: first-order term = alpha1 (1 + 1).
  pos.at<cv::Vec2d>(3, 3) = cv::Vec2d(3, 3);
  CHECK(evaluateObjective(p, pos, {0, 100, 0}).first == Approx(200));
  CHECK(evaluateObjective(p, pos, {0, 0, 10}).second == Approx(0).margin(1e-12));  // affine: no curvature
}
