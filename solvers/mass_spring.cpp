#include "solvers/mass_spring.hpp"

#include <cmath>

#include <ceres/jet.h>
#include <ceres/tiny_solver.h>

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

// TinySolver's function: the residuals and their Jacobian by automatic differentiation, as
// ceres::TinySolverAutoDiffFunction computes them, but with jet storage that lasts from point to
// point (the adapter sizes its own when it is made, which would be once per point).
class SpringFunction {
 public:
  using Scalar = double;
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = 2 };
  using Jet = ceres::Jet<double, NUM_PARAMETERS>;

  void set(const std::vector<Spring>& springs, SpringPhase phase) {
    residuals_ = {&springs, phase};
    jets_.resize(springs.size());  // grows only past the largest spring count so far
  }
  int NumResiduals() const { return residuals_.NumResiduals(); }

  bool operator()(const double* x, double* residuals, double* jacobian) const {
    if (!jacobian) return residuals_(x, residuals);
    const Jet xJet[NUM_PARAMETERS] = {Jet(x[0], 0), Jet(x[1], 1)};
    if (!residuals_(xJet, jets_.data())) return false;
    const int n = NumResiduals();
    for (int r = 0; r < n; ++r) {  // the Jacobian is column-major, n x 2
      residuals[r] = jets_[r].a;
      jacobian[r] = jets_[r].v[0];
      jacobian[n + r] = jets_[r].v[1];
    }
    return true;
  }

 private:
  SpringResiduals residuals_{nullptr, SpringPhase::Pull};
  mutable std::vector<Jet> jets_;
};
}  // namespace

struct MassSpringSolver::Tiny {
  SpringFunction function;
  ceres::TinySolver<SpringFunction> solver;  // reuses its buffers while the spring count stays
};

MassSpringSolver::MassSpringSolver(Options options) : tiny_(std::make_unique<Tiny>()) {
  auto& o = tiny_->solver.options;
  o.max_num_iterations = options.maxIterations;
  o.gradient_tolerance = options.gradientTolerance;
  o.parameter_tolerance = 1e-10;
  o.function_tolerance = 1e-12;
}
MassSpringSolver::~MassSpringSolver() = default;
MassSpringSolver::MassSpringSolver(MassSpringSolver&&) noexcept = default;
MassSpringSolver& MassSpringSolver::operator=(MassSpringSolver&&) noexcept = default;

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

SpringSolution MassSpringSolver::solve(cv::Point2d start, const std::vector<Spring>& springs, SpringPhase phase) {
  SpringSolution out;
  out.position = start;
  if (springs.empty()) return out;
  tiny_->function.set(springs, phase);
  Eigen::Vector2d x(start.x, start.y);
  const auto& summary = tiny_->solver.Solve(tiny_->function, &x);
  out.position = {x[0], x[1]};
  out.iterations = summary.iterations;
  const cv::Point2d f = netForce(out.position, springs, phase);
  out.force = std::sqrt(f.dot(f));
  return out;
}

SpringSolution MassSpringSolver::pushThenPull(cv::Point2d start, const std::vector<Spring>& springs) {
  const SpringSolution pushed = solve(start, springs, SpringPhase::Push);
  SpringSolution pulled = solve(pushed.position, springs, SpringPhase::Pull);
  pulled.iterations += pushed.iterations;
  return pulled;
}

}  // namespace tuv
