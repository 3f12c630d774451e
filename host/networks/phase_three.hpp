#pragma once
// Phase 3 of TemporalUV's training (the official 5.model_training/2.trianing_with_UV_img.py):
// everything together at the lower rate. One step is the official's three session calls, each on
// the weights the one before left:
//   1. G on phase 1's UV terms (phase 3 of lossTerms(): the UV adversaries x30, no
//      smoothness terms) and D_s, from the same weights (PhaseOne::generatorStep);
//   2. G on the image terms (ImageTerms::generatorGradient) with an Adam of its own whose
//      gradients are zeroed where |g| < 1e2, as the official clips them, and D_img, from the
//      same weights;
//   3. D_t on the current G's output (PhaseOne::temporalStep).
#include "host/networks/phase_one.hpp"
#include "host/networks/phase_two.hpp"

namespace tuv {

class PhaseThree {
 public:
  static constexpr double kOfficialGradientFloor = 1e2;  // the official's threshold

  // `one` and `image` are this phase's (their Adams at the phase's rate); G's second Adam is
  // built from `options`; its gradients under `gradientFloor` in magnitude are zeroed.
  PhaseThree(TensorPool& pool, Generator& g, PhaseOne& one, ImageTerms& image, const AdamOptions& options,
             double gradientFloor = kOfficialGradientFloor);
  void step(const TripletBatch& batch, const LossSchedule& schedule);
  // The second call apart: G's image-term gradients (unfloored) and D_img's, overwritten; then
  // the floor and both Adam steps.
  void imageGradients(const TripletBatch& batch, const LossSchedule& schedule);
  void applyImage();
  Adam& imageAdam() { return adamImage_; }  // G's Adam for the image terms
  // The fraction of G's image-term gradients the floor kept at the last step (downloads them:
  // for loss rows).
  double keptFraction();

 private:
  TensorPool& pool_;
  Generator& g_;
  PhaseOne& one_;
  ImageTerms& image_;
  Adam adamImage_;
  double gradientFloor_;
  Channels channels_;
  Elementwise elementwise_;
};

}  // namespace tuv
