#include "host/extend/extend.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/core/utility.hpp>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"
#include "host/extend/affine_fit.hpp"
#include "host/extend/labelling.hpp"
#include "solvers/mass_spring.hpp"

namespace tuv {

namespace {

// ------------------------------------------------------------------ one frame

struct PointResult {
  cv::Vec2f uv;
  int iterations = 0;
  size_t springTerms = 0;  // springs x iterations
  double force = 0;
  double extrapolateSeconds = 0, solveSeconds = 0;
};

class Extender {
 public:
  Extender(UvMap& uv, const cv::Mat& raw, const ExtendParams& p) : uv_(uv), rawKnown_(raw), p_(p) {}

  // Extrapolation, then the spring solve, for new pixel q of part k. Reads only pixels that
  // already have UVs (the raw ones and earlier fronts).
  PointResult solve(cv::Point q, int k, MassSpringSolver& solver) const {
    PointResult out;
    const auto t0 = Clock::now();
    const cv::Rect frame(0, 0, uv_.width(), uv_.height());
    std::vector<cv::Point> pts;
    std::vector<cv::Vec2f> uvs;
    AffineFit fit;
    bool fitted = false;
    for (int r = 1; r <= 6 && !fitted; ++r) {
      collect(q, k, r, 1, pts, uvs, nullptr);
      fitted = fitAffine(pts, uvs, q, fit);
    }
    cv::Vec2d start;
    if (fitted) {
      start = fit.at(q);
    } else {  // too few or collinear neighbours: their mean
      cv::Vec2d mean(0, 0);
      for (const auto& t : uvs) mean += cv::Vec2d(t[0], t[1]);
      start = uvs.empty() ? cv::Vec2d(0.5, 0.5) : mean / static_cast<double>(uvs.size());
    }
    start = cv::Vec2d(std::clamp(start[0], 0.0, 1.0), std::clamp(start[1], 0.0, 1.0));
    out.extrapolateSeconds = secondsSince(t0);

    const auto t1 = Clock::now();
    // Springs to the same-part pixels with UVs in the window: every stride-th one, and the ring
    // around the pixel. Rest lengths: image distance times the raw map's local scale.
    const int half = p_.window / 2;
    std::vector<cv::Point> springPts, rawPts;
    std::vector<cv::Vec2f> springUvs, rawUvs;
    collect(q, k, half, p_.stride, springPts, springUvs, &rawPts);
    for (size_t i = 0; i < springPts.size(); ++i)
      if (rawKnown_.at<uint8_t>(springPts[i])) rawUvs.push_back(springUvs[i]);
    const double span = p_.tile - 1;
    double scale = 0;  // texels per pixel
    AffineFit local;
    if (fitAffine(rawPts, rawUvs, q, local) || fitAffine(springPts, springUvs, q, local))
      scale = std::sqrt(std::abs(cv::determinant(local.a))) * span;
    if (!(scale > 0.05)) scale = fitted ? std::sqrt(std::abs(cv::determinant(fit.a))) * span : 1.0;
    scale = std::clamp(scale, 0.05, 50.0);
    std::vector<Spring> springs;
    springs.reserve(springPts.size());
    for (size_t i = 0; i < springPts.size(); ++i) {
      const cv::Point d = springPts[i] - q;
      springs.push_back({cv::Point2d(springUvs[i][0] * span, springUvs[i][1] * span), scale * std::hypot(d.x, d.y)});
    }
    const SpringSolution s = solver.pushThenPull(cv::Point2d(start[0] * span, start[1] * span), springs);
    // Kept inside the tile.
    out.uv = cv::Vec2f(static_cast<float>(std::clamp(s.position.x / span, 0.0, 1.0)),
                       static_cast<float>(std::clamp(s.position.y / span, 0.0, 1.0)));
    out.iterations = s.iterations;
    out.springTerms = springs.size() * static_cast<size_t>(s.iterations);
    out.force = s.force;
    out.solveSeconds = secondsSince(t1);
    return out;
  }

  void markDone(cv::Point q) { done_.at<uint8_t>(q) = 1; }
  void initDone(const cv::Mat& done) { done_ = done.clone(); }

 private:
  // Same-part pixels with UVs within `radius` of q, on a lattice of `stride` through q, plus
  // q's 8-neighbours; `rawOnly` (if given) receives those that came with the raw map.
  void collect(cv::Point q, int k, int radius, int stride, std::vector<cv::Point>& pts, std::vector<cv::Vec2f>& uvs,
               std::vector<cv::Point>* rawOnly) const {
    pts.clear();
    uvs.clear();
    if (rawOnly) rawOnly->clear();
    const int x0 = std::max(0, q.x - radius), x1 = std::min(uv_.width() - 1, q.x + radius);
    const int y0 = std::max(0, q.y - radius), y1 = std::min(uv_.height() - 1, q.y + radius);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const bool ring = std::abs(x - q.x) <= 1 && std::abs(y - q.y) <= 1;
        if (!ring && ((x - q.x) % stride != 0 || (y - q.y) % stride != 0)) continue;
        if (!done_.at<uint8_t>(y, x) || uv_.part.at<uint8_t>(y, x) != k) continue;
        pts.emplace_back(x, y);
        uvs.push_back(uv_.uv.at<cv::Vec2f>(y, x));
        if (rawOnly && rawKnown_.at<uint8_t>(y, x)) rawOnly->emplace_back(x, y);
      }
  }

  UvMap& uv_;
  const cv::Mat& rawKnown_;  // CV_8UC1: pixels whose UV came with the raw map
  cv::Mat done_;             // CV_8UC1: pixels that have a UV (raw or an earlier front)
  const ExtendParams& p_;
};

// Which texels of each part's tile hold a pixel already, to find free room. A pixel at texel
// position x uses floor(x) (nearest lookups with the official code's truncation) and round(x)
// (rounded nearest lookups, and the heaviest bilinear weight); a point moved to free texel q is
// put at q + 1/4 (the last texel: at N - 1), where both conventions agree.
class TexelOccupancy {
 public:
  TexelOccupancy(int tile, int radius) : tile_(tile), span_(tile - 1), grids_(kMaxPart + 1) {
    for (int dy = -radius; dy <= radius; ++dy)
      for (int dx = -radius; dx <= radius; ++dx)
        if (dx || dy) offsets_.emplace_back(dx, dy);
    // Nearest first; ties in a fixed order.
    std::stable_sort(offsets_.begin(), offsets_.end(), [](cv::Point a, cv::Point b) { return a.dot(a) < b.dot(b); });
  }
  cv::Point2d position(cv::Vec2f uv) const { return {uv[0] * span_, (1 - uv[1]) * span_}; }
  int clampTexel(double t) const { return std::clamp(static_cast<int>(t), 0, tile_ - 1); }
  cv::Mat& grid(int part) {
    if (grids_[part].empty()) grids_[part] = cv::Mat(tile_, tile_, CV_8UC1, cv::Scalar(0));
    return grids_[part];
  }
  void mark(int part, cv::Vec2f uv) {
    const cv::Point2d p = position(uv);
    for (double x : {std::floor(p.x), std::floor(p.x + 0.5)})
      for (double y : {std::floor(p.y), std::floor(p.y + 0.5)})
        grid(part).at<uint8_t>(clampTexel(y), clampTexel(x)) = 1;
  }
  // uv moved to the nearest free texel's centre, if it sits on a used one; false if it did not move.
  bool moveToFree(int part, cv::Vec2f& uv) {
    cv::Mat& g = grid(part);
    const cv::Point2d p = position(uv);
    bool used = false;
    for (double x : {std::floor(p.x), std::floor(p.x + 0.5)})
      for (double y : {std::floor(p.y), std::floor(p.y + 0.5)})
        used = used || g.at<uint8_t>(clampTexel(y), clampTexel(x));
    if (!used) return false;
    const cv::Point t(clampTexel(p.x + 0.5), clampTexel(p.y + 0.5));
    for (const cv::Point d : offsets_) {
      const cv::Point q = t + d;
      if (q.x < 0 || q.y < 0 || q.x >= tile_ || q.y >= tile_ || g.at<uint8_t>(q)) continue;
      // q + 1/4, but the last texel is exactly N - 1 (no further room inside the tile).
      auto inside = [&](int t) { return t == tile_ - 1 ? 1.0 : (t + 0.25) / span_; };
      uv = cv::Vec2f(static_cast<float>(inside(q.x)), static_cast<float>(1 - inside(q.y)));
      return true;
    }
    return false;
  }

 private:
  int tile_;
  double span_;
  std::vector<cv::Mat> grids_;
  std::vector<cv::Point> offsets_;
};

// The texels the known UVs occupy (none without --free-texel-radius).
TexelOccupancy occupiedBy(const UvMap& uv, const cv::Mat& known, const ExtendParams& params) {
  TexelOccupancy occupancy(params.tile, params.freeTexelRadius);
  if (params.freeTexelRadius > 0)
    for (int y = 0; y < uv.height(); ++y)
      for (int x = 0; x < uv.width(); ++x)
        if (known.at<uint8_t>(y, x)) occupancy.mark(uv.part.at<uint8_t>(y, x), uv.uv.at<cv::Vec2f>(y, x));
  return occupancy;
}

// One point's solve in the stats; its iterations and force also into the sums of their means.
void addToStats(const PointResult& r, ExtendStats& stats, double& iterSum, double& forceSum) {
  iterSum += r.iterations;
  forceSum += r.force;
  stats.springTerms += r.springTerms;
  stats.maxIterations = std::max(stats.maxIterations, r.iterations);
  stats.maxForce = std::max(stats.maxForce, r.force);
  stats.extrapolateSeconds += r.extrapolateSeconds;
  stats.solveSeconds += r.solveSeconds;
}
}  // namespace

UvMap extendUv(const UvMap& raw, const cv::Mat& mask, const cv::Mat& labels, const ExtendParams& params,
               ExtendStats* statsOut) {
  ExtendStats stats;
  UvMap uv = raw.clone();
  uv.keepInside(mask);
  if (params.singleChart) uv.part.setTo(1, uv.part > 0);
  const double maskArea = cv::countNonZero(mask);
  const cv::Mat known = uv.part > 0;
  const double knownArea = cv::countNonZero(known);
  if (maskArea == 0) throw Error("the mask is empty");
  if (knownArea == 0) throw Error("no raw UV lies inside the mask (nothing to extend from)");
  stats.coverageBefore = knownArea / maskArea;

  // 2. Labelling, front by front: growing parts first, then whatever is left.
  auto t0 = Clock::now();
  std::vector<std::vector<cv::Point>> fronts;
  const cv::Mat user = params.singleChart ? cv::Mat() : labels;
  growLabels(uv.part, mask, user, params.singleChart ? anyPartMayGrow : partMayGrow, fronts);
  if (!params.singleChart) growLabels(uv.part, mask, user, anyPartMayGrow, fronts);
  stats.labelSeconds = secondsSince(t0);
  stats.fronts = static_cast<int>(fronts.size());

  // 3 + 4. Extrapolation and springs, front by front; a front's points in parallel.
  Extender extender(uv, known, params);
  extender.initDone(known);
  MassSpringSolver::Options solverOptions;
  solverOptions.maxIterations = params.maxIterations;
  double iterSum = 0, forceSum = 0;
  TexelOccupancy occupancy = occupiedBy(uv, known, params);
  for (const auto& front : fronts) {
    std::vector<PointResult> results(front.size());
    cv::parallel_for_(cv::Range(0, static_cast<int>(front.size())), [&](const cv::Range& range) {
      MassSpringSolver solver(solverOptions);  // one per thread: it keeps its buffers from point to point
      for (int i = range.start; i < range.end; ++i)
        results[i] = extender.solve(front[i], uv.part.at<uint8_t>(front[i]), solver);
    });
    for (size_t i = 0; i < front.size(); ++i) {
      // In row-major order, so the result does not depend on the threads.
      if (params.freeTexelRadius > 0) {
        const int part = uv.part.at<uint8_t>(front[i]);
        if (occupancy.moveToFree(part, results[i].uv)) ++stats.movedToFreeTexels;
        occupancy.mark(part, results[i].uv);
      }
      uv.uv.at<cv::Vec2f>(front[i]) = results[i].uv;
      extender.markDone(front[i]);
      addToStats(results[i], stats, iterSum, forceSum);
    }
    stats.pointsAdded += front.size();
  }
  if (stats.pointsAdded > 0) {
    stats.meanIterations = iterSum / stats.pointsAdded;
    stats.meanForce = forceSum / stats.pointsAdded;
  }
  stats.coverageAfter = cv::countNonZero((uv.part > 0) & mask) / maskArea;
  if (statsOut) *statsOut = stats;
  return uv;
}

}  // namespace tuv
