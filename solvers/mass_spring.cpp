#include "solvers/mass_spring.hpp"

#include <cmath>

#include <ceres/tiny_solver.h>
#include <ceres/tiny_solver_autodiff_function.h>

namespace tuv {

namespace {
// Residual j: the spring's extension |P_j - X| - L_j (zero for a stretched spring while pushing).
struct SpringResiduals {
  const std::vector<Spring>* springs;
  SpringPhase phase;
  int NumResiduals() const { return static_cast<int>(springs->size()); }

  template <typename T>
  bool operator()(const T* const x, T* residuals) const {
    for (size_t j = 0; j < springs->size(); ++j) {
      const Spring& s = (*springs)[j];
      const T dx = T(s.anchor.x) - x[0], dy = T(s.anchor.y) - x[1];
      const T length = sqrt(dx * dx + dy * dy + T(1e-12));  // smooth where X sits on an anchor
      T r = length - T(s.rest);
      if (phase == SpringPhase::Push && r > T(0)) r = T(0);
      residuals[j] = r;
    }
    return true;
  }
};

using SpringFunction = ceres::TinySolverAutoDiffFunction<SpringResiduals, Eigen::Dynamic, 2>;
}  // namespace

cv::Point2d MassSpringSolver::netForce(cv::Point2d x, const std::vector<Spring>& springs, SpringPhase phase) {
  cv::Point2d f(0, 0);
  for (const Spring& s : springs) {
    const cv::Point2d d = s.anchor - x;
    const double length = std::sqrt(d.dot(d) + 1e-12);
    double r = length - s.rest;
    if (phase == SpringPhase::Push && r > 0) r = 0;
    f += r * d / length;
  }
  return f;
}

SpringSolution MassSpringSolver::solve(cv::Point2d start, const std::vector<Spring>& springs, SpringPhase phase) const {
  SpringSolution out;
  out.position = start;
  if (springs.empty()) return out;
  SpringResiduals residuals{&springs, phase};
  SpringFunction function(residuals);
  ceres::TinySolver<SpringFunction> solver;
  solver.options.max_num_iterations = options_.maxIterations;
  solver.options.gradient_tolerance = options_.gradientTolerance;
  solver.options.parameter_tolerance = 1e-10;
  solver.options.function_tolerance = 1e-12;
  Eigen::Vector2d x(start.x, start.y);
  const auto& summary = solver.Solve(function, &x);
  out.position = {x[0], x[1]};
  out.iterations = summary.iterations;
  const cv::Point2d f = netForce(out.position, springs, phase);
  out.force = std::sqrt(f.dot(f));
  return out;
}

SpringSolution MassSpringSolver::pushThenPull(cv::Point2d start, const std::vector<Spring>& springs) const {
  const SpringSolution pushed = solve(start, springs, SpringPhase::Push);
  SpringSolution pulled = solve(pushed.position, springs, SpringPhase::Pull);
  pulled.iterations += pushed.iterations;
  return pulled;
}

}  // namespace tuv
