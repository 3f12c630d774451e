#pragma once
// Extension step 3: the linear extrapolation of UVs from a pixel's neighbours.
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>

namespace tuv {

// Least-squares affine fit uv = A (x, y) + b over samples; false when they are too few or
// (nearly) collinear.
struct AffineFit {
  cv::Matx22d a;
  cv::Vec2d b;
  cv::Point origin;
  cv::Vec2d at(cv::Point p) const {
    const cv::Vec2d d(p.x - origin.x, p.y - origin.y);
    return a * d + b;
  }
};

inline bool fitAffine(const std::vector<cv::Point>& pts, const std::vector<cv::Vec2f>& uvs, cv::Point origin,
                      AffineFit& fit) {
  if (pts.size() < 3) return false;
  cv::Matx33d m = cv::Matx33d::zeros();
  cv::Vec3d ru(0, 0, 0), rv(0, 0, 0);
  for (size_t i = 0; i < pts.size(); ++i) {
    const cv::Vec3d f(1, pts[i].x - origin.x, pts[i].y - origin.y);
    m += f * f.t();
    ru += f * static_cast<double>(uvs[i][0]);
    rv += f * static_cast<double>(uvs[i][1]);
  }
  // Collinear points make the normal matrix singular; relative test on its determinant.
  const double scale = m(1, 1) * m(2, 2) + 1e-12;
  if (std::abs(cv::determinant(m)) < 1e-6 * m(0, 0) * scale) return false;
  const cv::Matx33d inv = m.inv(cv::DECOMP_CHOLESKY);
  const cv::Vec3d cu = inv * ru, cv_ = inv * rv;
  fit.origin = origin;
  fit.b = cv::Vec2d(cu[0], cv_[0]);
  fit.a = cv::Matx22d(cu[1], cu[2], cv_[1], cv_[2]);
  return true;
}

}  // namespace tuv
