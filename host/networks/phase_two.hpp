#pragma once
// Phase 2 of TemporalUV's training (issue 14; the official
// 5.model_training/1.training_img_discriminator.py): D_img alone learns, G frozen. G's parts and
// U, V on the three frames of each triplet render T_o (host/nn/render.hpp), masked by where the
// real frames are not black (the official get_mask over the triplet's nine channels); D_img tells
// those rendered triplets from the real frames' (nine channels: frames t-1, t, t+1, B, G, R),
// both in 0..255 as the official feeds them.
#include "host/networks/discriminator.hpp"
#include "host/networks/generator.hpp"
#include "host/networks/phase_one.hpp"
#include "host/nn/render.hpp"

namespace tuv {

class PhaseTwo {
 public:
  // `texture`: T_o, 3 x TH x TW (B, G, R in 0..1) in `atlas`'s layout; D_img takes 9 channels.
  PhaseTwo(TensorPool& pool, Generator& g, Discriminator& image, const Tensor& texture, const AtlasLayout& atlas,
           const AdamOptions& options);
  // One step of D_img on `batch` (its `image` needed); G is only run.
  void step(const TripletBatch& batch);
  const Tensor& loss() const { return loss_; }  // D_img's real + fake of the last step
  int steps() const { return adam_.steps(); }
  // The rendered, masked triplet of the last step (B x 9 x h x w, 0..255): for sample pictures.
  const Tensor& rendered() const { return fake_; }

 private:
  TensorPool& pool_;
  Generator& g_;
  Discriminator& d_;
  const Tensor& texture_;
  Render render_;
  Adam adam_;
  Channels channels_;
  Elementwise elementwise_;
  SmoothnessMask parts_;
  BceWithLogits bce_;
  cl::Kernel mask_;
  Tensor loss_, fake_;
};

}  // namespace tuv
