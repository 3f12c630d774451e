#include "host/optimize/objective.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace tuv {

cv::Mat texelPositions(const UvMap& uv, int tile) {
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

UvMap fromTexelPositions(const cv::Mat& positions, const cv::Mat& part, int tile) {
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
  int texel[4];          // atlas texel indices
  double w[4];           // weights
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

ObjectiveValue evaluateObjective(const UvProblem& problem, const cv::Mat& positions, const ObjectiveWeights& weights,
                                 cv::Mat* gradient) {
  const cv::Mat& part = problem.part;
  const int h = part.rows, w = part.cols;
  ObjectiveValue value;
  cv::Mat grad(part.size(), CV_64FC2, cv::Scalar(0, 0));

  // ---- image term
  std::vector<cv::Point> fg;
  cv::findNonZero(part, fg);
  if (weights.image != 0 && !fg.empty()) {
    const size_t texels = problem.atlas.size().area();
    std::vector<cv::Vec3d> num(texels, cv::Vec3d(0, 0, 0)), tex(texels), adj(texels, cv::Vec3d(0, 0, 0));
    std::vector<double> den(texels, 0.0);
    std::vector<Footprint> fps(fg.size());
    auto colour = [&](cv::Point q) {
      const cv::Vec4f c = problem.image.at<cv::Vec4f>(q);
      return cv::Vec3d(c[0], c[1], c[2]);
    };
    for (size_t i = 0; i < fg.size(); ++i) {
      fps[i] = footprint(positions.at<cv::Vec2d>(fg[i]), part.at<uint8_t>(fg[i]), problem.atlas);
      for (int k = 0; k < 4; ++k) {
        num[fps[i].texel[k]] += fps[i].w[k] * colour(fg[i]);
        den[fps[i].texel[k]] += fps[i].w[k];
      }
    }
    for (size_t t = 0; t < texels; ++t) tex[t] = den[t] > 0 ? num[t] / den[t] : cv::Vec3d(0, 0, 0);
    const double c = weights.image * 255.0 * 255.0 / (3.0 * fg.size());
    std::vector<cv::Vec3d> residual(fg.size());
    for (size_t i = 0; i < fg.size(); ++i) {
      cv::Vec3d r(0, 0, 0);
      for (int k = 0; k < 4; ++k) r += fps[i].w[k] * tex[fps[i].texel[k]];
      residual[i] = r - colour(fg[i]);
      value.image += c * residual[i].dot(residual[i]);
      for (int k = 0; k < 4; ++k) adj[fps[i].texel[k]] += fps[i].w[k] * residual[i];  // G(t)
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
  }

  // ---- smoothness terms: finite differences between same-part pixels
  auto P = [&](int y, int x) { return positions.at<cv::Vec2d>(y, x); };
  auto G = [&](int y, int x) -> cv::Vec2d& { return grad.at<cv::Vec2d>(y, x); };
  const SmoothnessCounts counts = countSmoothnessTerms(part);
  if (weights.alpha1 != 0) {
    for (int dir = 0; dir < 2; ++dir) {
      const int dy = dir, dx = 1 - dir;
      const size_t pairs = counts.pairs[dir];
      if (!pairs) continue;
      const double k = weights.alpha1 / pairs;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          if (!samePart(part, y, x, y + dy, x + dx)) continue;
          const cv::Vec2d d = P(y + dy, x + dx) - P(y, x);
          value.first += k * d.dot(d);
          G(y + dy, x + dx) += 2 * k * d;
          G(y, x) -= 2 * k * d;
        }
    }
  }
  if (weights.alpha2 != 0) {
    // p_xx and p_yy on same-part triples, p_xy (counted twice: p_xy and p_yx) on same-part quads.
    for (int dir = 0; dir < 2; ++dir) {
      const int dy = dir, dx = 1 - dir;
      const size_t n = counts.triples[dir];
      if (!n) continue;
      const double k = weights.alpha2 / n;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          if (!(samePart(part, y, x, y - dy, x - dx) && samePart(part, y, x, y + dy, x + dx))) continue;
          const cv::Vec2d d = P(y - dy, x - dx) - 2 * P(y, x) + P(y + dy, x + dx);
          value.second += k * d.dot(d);
          G(y - dy, x - dx) += 2 * k * d;
          G(y, x) -= 4 * k * d;
          G(y + dy, x + dx) += 2 * k * d;
        }
    }
    const size_t n = counts.quads;
    auto quad = [&](int y, int x) {
      return samePart(part, y, x, y, x + 1) && samePart(part, y, x, y + 1, x) && samePart(part, y, x, y + 1, x + 1);
    };
    if (n) {
      const double k = 2 * weights.alpha2 / n;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          if (!quad(y, x)) continue;
          const cv::Vec2d d = P(y + 1, x + 1) - P(y, x + 1) - P(y + 1, x) + P(y, x);
          value.second += k * d.dot(d);
          G(y + 1, x + 1) += 2 * k * d;
          G(y, x + 1) -= 2 * k * d;
          G(y + 1, x) -= 2 * k * d;
          G(y, x) += 2 * k * d;
        }
    }
  }
  if (gradient) *gradient = grad;
  return value;
}

}  // namespace tuv
