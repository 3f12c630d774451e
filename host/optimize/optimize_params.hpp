#pragma once
// The parameters of UV optimization (`tuv optimize`, `optimize.*` in `tuv run`).
#include <string>

#include "host/core/params.hpp"
#include "host/optimize/objective.hpp"

namespace tuv {

struct OptimizeParams {
  ObjectiveWeights weights;
  // Measured (300 steps): on the official 720x940 sample the paper's plain gradient descent at
  // rate 10 ends at L = 548 against Adam's 2158 (rebuilt frame 38.8 vs 40.1 dB), but on the
  // 256x256 synthetic demo frames it runs away (texel drift 138.8 against 4.4): the terms are
  // means, so a descent step grows as the frame shrinks. Adam's steps are in texels whatever
  // the frame size, so it is the default.
  enum class Method { Adam, GradientDescent };
  Method method = Method::Adam;
  // Adam's moment decays and epsilon (Kingma and Ba's defaults).
  static constexpr double kAdamBeta1 = 0.9, kAdamBeta2 = 0.999, kAdamEpsilon = 1e-8;
  double rate = 0.05;  // texels per step (adam) or per unit of gradient (gd, the paper's 10)
  int steps = 300;
  int lossEvery = 10;    // evaluate (and record) the loss every this many steps
  double tolerance = 0;  // stop when the loss falls by less than this fraction over lossEvery steps
  // Coarse to fine: optimise first on 2x, 4x, ... smaller copies of the frame (each 2x2 block
  // one pixel of its most common part), `steps` steps each, and carry the moves down. 1 = off.
  int levels = 1;

  // The parameters users set (`tuv optimize`, `optimize.*`).
  void declare(ParamTable& table);
  void validate() const { validateOptions(*this); }
};

}  // namespace tuv
