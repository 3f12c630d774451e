#include "host/optimize/objective.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace tuv {

cv::Mat pixelTilePositions(const UvMap& uv, int tile) {
  cv::Mat p(uv.size(), CV_64FC2, cv::Scalar(0, 0));
  const double span = tile - 1;
  for (int y = 0; y < uv.height(); ++y)
    for (int x = 0; x < uv.width(); ++x)
      if (uv.valid(y, x)) {
        const cv::Vec2f t = uv.uv.at<cv::Vec2f>(y, x);
        p.at<cv::Vec2d>(y, x) = cv::Vec2d(t[0] * span, (1 - t[1]) * span);
      }
  return p;
}

UvMap fromPixelTilePositions(const cv::Mat& positions, const cv::Mat& part, int tile) {
  UvMap uv(part.cols, part.rows);
  part.copyTo(uv.part);
  const double span = tile - 1;
  for (int y = 0; y < part.rows; ++y)
    for (int x = 0; x < part.cols; ++x)
      if (part.at<uint8_t>(y, x)) {
        const cv::Vec2d p = positions.at<cv::Vec2d>(y, x);
        uv.uv.at<cv::Vec2f>(y, x) = cv::Vec2f(static_cast<float>(std::clamp(p[0] / span, 0.0, 1.0)),
                                              static_cast<float>(std::clamp(1 - p[1] / span, 0.0, 1.0)));
      }
  return uv;
}

namespace {
// The warp kernels' bilinear footprint at texel position p, and the weights' derivatives.
struct Footprint {
  int texel[4];  // atlas texel indices
  double w[4];   // weights
  double dwdx[4], dwdy[4];
};

Footprint footprint(cv::Vec2d p, int part, const AtlasLayout& atlas) {
  const int n = atlas.tile;
  const double px = std::clamp(p[0], 0.0, n - 1.0), py = std::clamp(p[1], 0.0, n - 1.0);
  const int x0 = std::min(static_cast<int>(px), n - 2), y0 = std::min(static_cast<int>(py), n - 2);
  const double fx = px - x0, fy = py - y0;
  const cv::Rect r = atlas.tileRect(part);
  const int base = (r.y + y0) * atlas.width() + r.x + x0, row = atlas.width();
  Footprint f{{base, base + 1, base + row, base + row + 1},
              {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy},
              {-(1 - fy), 1 - fy, -fy, fy},
              {-(1 - fx), -fx, 1 - fx, fx}};
  return f;
}

}  // namespace

bool samePart(const cv::Mat& part, int y0, int x0, int y1, int x1) {
  if (y1 < 0 || x1 < 0 || y1 >= part.rows || x1 >= part.cols) return false;
  const int a = part.at<uint8_t>(y0, x0);
  return a != 0 && a == part.at<uint8_t>(y1, x1);
}

SmoothnessCounts countSmoothnessTerms(const cv::Mat& part) {
  SmoothnessCounts c;
  for (int y = 0; y < part.rows; ++y)
    for (int x = 0; x < part.cols; ++x) {
      if (!part.at<uint8_t>(y, x)) continue;
      ++c.foreground;
      c.pairs[0] += samePart(part, y, x, y, x + 1);
      c.pairs[1] += samePart(part, y, x, y + 1, x);
      c.triples[0] += samePart(part, y, x, y, x - 1) && samePart(part, y, x, y, x + 1);
      c.triples[1] += samePart(part, y, x, y - 1, x) && samePart(part, y, x, y + 1, x);
      c.quads += samePart(part, y, x, y, x + 1) && samePart(part, y, x, y + 1, x) && samePart(part, y, x, y + 1, x + 1);
    }
  return c;
}

namespace {
// The image term (added to grad when `gradient`), over the foreground pixels fg.
double imageTerm(const UvProblem& problem, const cv::Mat& positions, const std::vector<cv::Point>& fg, double weight,
                 bool gradient, cv::Mat& grad) {
  const cv::Mat& part = problem.part;
  const size_t texels = problem.atlas.size().area();
  std::vector<cv::Vec3d> num(texels, cv::Vec3d(0, 0, 0)), tex(texels), adj(texels, cv::Vec3d(0, 0, 0));
  std::vector<double> den(texels, 0.0);
  std::vector<Footprint> fps(fg.size());
  auto colour = [&](cv::Point q) {
    const cv::Vec4f c = problem.image.at<cv::Vec4f>(q);
    return cv::Vec3d(c[0], c[1], c[2]);
  };
  // T: the frame splatted through the positions.
  for (size_t i = 0; i < fg.size(); ++i) {
    fps[i] = footprint(positions.at<cv::Vec2d>(fg[i]), part.at<uint8_t>(fg[i]), problem.atlas);
    for (int k = 0; k < 4; ++k) {
      num[fps[i].texel[k]] += fps[i].w[k] * colour(fg[i]);
      den[fps[i].texel[k]] += fps[i].w[k];
    }
  }
  for (size_t t = 0; t < texels; ++t) tex[t] = den[t] > 0 ? num[t] / den[t] : cv::Vec3d(0, 0, 0);
  // R - I, the term, and the adjoint G(t) of the texture.
  double value = 0;
  const double c = weight * 255.0 * 255.0 / (3.0 * fg.size());
  std::vector<cv::Vec3d> residual(fg.size());
  for (size_t i = 0; i < fg.size(); ++i) {
    cv::Vec3d r(0, 0, 0);
    for (int k = 0; k < 4; ++k) r += fps[i].w[k] * tex[fps[i].texel[k]];
    residual[i] = r - colour(fg[i]);
    value += c * residual[i].dot(residual[i]);
    for (int k = 0; k < 4; ++k) adj[fps[i].texel[k]] += fps[i].w[k] * residual[i];
  }
  if (gradient)
    for (size_t i = 0; i < fg.size(); ++i) {
      // Lookup path: r . dR/dp through the weights; texture path: each texel y splats into
      // moves T(t) by dw (I(y) - T(t)) / D(t), seen by every pixel through G(t).
      cv::Vec2d g(0, 0);
      const cv::Vec3d iy = colour(fg[i]);
      for (int k = 0; k < 4; ++k) {
        const int t = fps[i].texel[k];
        double s = residual[i].dot(tex[t]);
        if (den[t] > 0) s += adj[t].dot(iy - tex[t]) / den[t];
        g += cv::Vec2d(fps[i].dwdx[k], fps[i].dwdy[k]) * s;
      }
      grad.at<cv::Vec2d>(fg[i]) += 2 * c * g;
    }
  return value;
}

// A smoothness stencil: d = sum_i c_i p(y + dy_i, x + dx_i), counted at every (y, x) where
// its pixels are all of one part.
struct StencilPoint {
  int dy, dx;
  double c;
};

// Adds k |d|^2 over the stencil's places to value, and its gradient 2 k c_i d to grad.
template <size_t N, class Counts>
void addStencil(const cv::Mat& positions, const StencilPoint (&points)[N], double k, Counts counts, double& value,
                cv::Mat& grad) {
  for (int y = 0; y < positions.rows; ++y)
    for (int x = 0; x < positions.cols; ++x) {
      if (!counts(y, x)) continue;
      cv::Vec2d d = points[0].c * positions.at<cv::Vec2d>(y + points[0].dy, x + points[0].dx);
      for (size_t i = 1; i < N; ++i) d += points[i].c * positions.at<cv::Vec2d>(y + points[i].dy, x + points[i].dx);
      value += k * d.dot(d);
      for (const StencilPoint& q : points) grad.at<cv::Vec2d>(y + q.dy, x + q.dx) += 2 * q.c * k * d;
    }
}

// The first-order term: alpha1 times the mean of |p(x + e) - p(x)|^2 over same-part pairs,
// along x (dir 0) and y (dir 1); its gradient is added to grad.
double firstOrderTerm(const cv::Mat& part, const cv::Mat& positions, const SmoothnessCounts& counts, double alpha1,
                      cv::Mat& grad) {
  double value = 0;
  for (int dir = 0; dir < 2; ++dir) {
    const int dy = dir, dx = 1 - dir;
    if (!counts.pairs[dir]) continue;
    const StencilPoint pair[] = {{dy, dx, 1}, {0, 0, -1}};
    addStencil(
        positions, pair, alpha1 / counts.pairs[dir], [&](int y, int x) { return samePart(part, y, x, y + dy, x + dx); },
        value, grad);
  }
  return value;
}

// The second-order term: p_xx and p_yy on same-part triples, p_xy (counted twice: p_xy and
// p_yx) on same-part quads; its gradient is added to grad.
double secondOrderTerm(const cv::Mat& part, const cv::Mat& positions, const SmoothnessCounts& counts, double alpha2,
                       cv::Mat& grad) {
  double value = 0;
  for (int dir = 0; dir < 2; ++dir) {
    const int dy = dir, dx = 1 - dir;
    if (!counts.triples[dir]) continue;
    const StencilPoint triple[] = {{-dy, -dx, 1}, {0, 0, -2}, {dy, dx, 1}};
    addStencil(
        positions, triple, alpha2 / counts.triples[dir],
        [&](int y, int x) { return samePart(part, y, x, y - dy, x - dx) && samePart(part, y, x, y + dy, x + dx); },
        value, grad);
  }
  if (!counts.quads) return value;
  const StencilPoint quad[] = {{1, 1, 1}, {0, 1, -1}, {1, 0, -1}, {0, 0, 1}};
  addStencil(
      positions, quad, 2 * alpha2 / counts.quads,
      [&](int y, int x) {
        return samePart(part, y, x, y, x + 1) && samePart(part, y, x, y + 1, x) && samePart(part, y, x, y + 1, x + 1);
      },
      value, grad);
  return value;
}
}  // namespace

ObjectiveValue evaluateObjective(const UvProblem& problem, const cv::Mat& positions, const ObjectiveWeights& weights,
                                 cv::Mat* gradient) {
  const cv::Mat& part = problem.part;
  ObjectiveValue value;
  cv::Mat grad(part.size(), CV_64FC2, cv::Scalar(0, 0));
  std::vector<cv::Point> fg;
  cv::findNonZero(part, fg);
  if (weights.image != 0 && !fg.empty())
    value.image = imageTerm(problem, positions, fg, weights.image, gradient != nullptr, grad);
  // The smoothness terms: finite differences between same-part pixels.
  const SmoothnessCounts counts = countSmoothnessTerms(part);
  if (weights.alpha1 != 0) value.first = firstOrderTerm(part, positions, counts, weights.alpha1, grad);
  if (weights.alpha2 != 0) value.second = secondOrderTerm(part, positions, counts, weights.alpha2, grad);
  if (gradient) *gradient = grad;
  return value;
}

}  // namespace tuv
