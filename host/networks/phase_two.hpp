#pragma once
// The image-space terms of TemporalUV's training, and phase 2.
//
// ImageTerms: G's parts and U, V on the three frames of each triplet render T_o
// (host/nn/render.hpp), masked by where the real frames are not black (the official get_mask over
// the triplet's nine channels); D_img tells those rendered triplets from the real frames' (nine
// channels: frames t-1, t, t+1, B, G, R), both in 0..255 as the official feeds them. In phase 3
// (the official 2.trianing_with_UV_img.py) G also learns from them: the image L2 term,
// mean((fake - real)^2) + mean((r_t-1 - r_t)^2) + mean((r_t - r_t+1)^2) on the renders r, times
// 1e-2; and D_img's adversarial term times 10. Their gradient reaches G's U, V through the
// render (bilinear), not its parts (the official's straight-through gradient into the part logits
// through the tile offsets is not reproduced).
//
// Phase 2 (the official 1.training_img_discriminator.py): D_img alone learns, G frozen.
#include "host/networks/adversary.hpp"
#include "host/networks/discriminator.hpp"
#include "host/networks/generator.hpp"
#include "host/networks/phase_one.hpp"
#include "host/nn/render.hpp"

namespace tuv {

class ImageTerms {
 public:
  // `texture`: T_o, 3 x TH x TW (B, G, R in 0..1) in `atlas`'s layout; D_img takes 9 channels.
  ImageTerms(TensorPool& pool, Discriminator& image, const Tensor& texture, const AtlasLayout& atlas,
             const AdamOptions& options);
  // Renders G's output `out` (3B x 27 x h x w) on the batch (its `image` needed): rendered(),
  // the fake and the real triplets.
  void render(const TripletBatch& batch, const Tensor& out);
  // Phase 3: G's gradient of the image terms of the last render() into dUv (3B x 2 x h x w,
  // overwritten), from D_img's current weights; the losses into imageL2() and ganImage().
  void generatorGradient(const LossSchedule& schedule, Tensor& dUv);
  // D_img's loss on the last render() (real 1, fake 0) and its gradients (overwritten), then
  // one Adam step: discriminatorGradients(), applyDiscriminator().
  void discriminatorStep();
  void discriminatorGradients();
  void applyDiscriminator();

  const Tensor& discriminatorLoss() const { return loss_; }  // of the last discriminatorStep()
  const Tensor& imageL2() const { return imageL2_; }
  const Tensor& ganImage() const { return ganImage_; }
  // The rendered, masked triplet of the last render() (B x 9 x h x w, 0..255): sample pictures.
  const Tensor& rendered() const { return fake_; }
  Adam& adam() { return adam_; }

 private:
  void mask(Tensor& x);  // zero where the real triplet is black

  TensorPool& pool_;
  Discriminator& d_;
  const Tensor& texture_;
  Render render_;
  Adam adam_;
  Channels channels_;
  Elementwise elementwise_;
  SmoothnessMask parts_;
  Adversary adversary_;
  DistanceLoss l2_;
  UvSmoothness temporal_;
  cl::Kernel mask_;
  // The last render(): its inputs (G's U, V and parts) and outputs.
  Tensor uv_, partMap_, frames_, real_, fake_;
  Tensor loss_, imageL2_, ganImage_;
};

// The C++ reference of ImageTerms' mask (kernels/nn_phase_two.cl), on B x channels x plane
// values: `fake` zeroed at every pixel where all `channels` of `real` are <= 0.
void maskByRealReference(const std::vector<double>& real, int channels, int plane, std::vector<double>& fake);

class PhaseTwo {
 public:
  PhaseTwo(TensorPool& pool, Generator& g, ImageTerms& image) : pool_(pool), g_(g), image_(image) {}
  // One step of D_img on `batch` (its `image` needed); G is only run: gradients(), then
  // ImageTerms::applyDiscriminator().
  void step(const TripletBatch& batch);
  void gradients(const TripletBatch& batch);

 private:
  TensorPool& pool_;
  Generator& g_;
  ImageTerms& image_;
};

}  // namespace tuv
