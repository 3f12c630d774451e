#pragma once
// The mass-spring equilibrium of UV extension (paper §4.1, supplement §A). A new point X in
// texture space is joined by springs to points P_j that already have UVs; spring j has rest
// length L_j (texels). Its force on X is (|P_j - X| - L_j) along (P_j - X): a stretched spring
// pulls, a compressed one pushes. The equilibrium, where the forces sum to zero, is the minimum
// of the spring energy 1/2 sum (|P_j - X| - L_j)^2, a least-squares problem in two unknowns,
// solved with Ceres' TinySolver and automatic derivatives. A solver object keeps its TinySolver
// and buffers from point to point, so it is not thread safe: one per thread.
//
//   Push: only compressed springs act, opening room at the outline: X moves away from points it
//         is too close to.
//   Pull: every spring acts, keeping the texture compact.
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

namespace tuv {

struct Spring {
  cv::Point2d anchor;  // P_j, texels
  double rest = 0;     // L_j, texels
};

enum class SpringPhase { Push, Pull };

struct SpringSolution {
  cv::Point2d position;
  int iterations = 0;
  double force = 0;  // |sum of forces| at the solution, texels
};

class MassSpringSolver {
 public:
  struct Options {
    int maxIterations = 50;
    double gradientTolerance = 1e-9;
  };
  MassSpringSolver() : MassSpringSolver(Options{}) {}
  explicit MassSpringSolver(Options options);
  ~MassSpringSolver();
  MassSpringSolver(MassSpringSolver&&) noexcept;
  MassSpringSolver& operator=(MassSpringSolver&&) noexcept;

  SpringSolution solve(cv::Point2d start, const std::vector<Spring>& springs, SpringPhase phase);
  // Push from `start`, then pull from where the push stopped.
  SpringSolution pushThenPull(cv::Point2d start, const std::vector<Spring>& springs);

  // The net force on a point at x (the negative gradient of the energy).
  static cv::Point2d netForce(cv::Point2d x, const std::vector<Spring>& springs, SpringPhase phase);

 private:
  struct Tiny;  // the Ceres solver and its buffers (kept out of this header)
  std::unique_ptr<Tiny> tiny_;
};

}  // namespace tuv
