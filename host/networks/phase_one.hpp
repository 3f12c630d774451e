#pragma once
// Phase 1 of TemporalUV's training (the official 5.model_training/0.training_with_UV.py):
// G on the three frames of each triplet, its supervised losses on the first frame, the UV
// smoothness terms and two adversaries, D_s on the first frame's U, V and D_t on the triplet's.
// Not in the official: the temporal L2 (Term::TemporalL2), on all three frames, compares
// the change of G's U, V from one frame of a triplet to the next at each pixel with P^f's: the
// L2 alone lets G's error change freely from frame to frame, and that change is the drift. With
// temporalL2OfResidual, G's change is compared with its base's (Generator::uvBase) instead.
// As the official's session calls: G and D_s are updated from the same weights, then D_t on the
// updated G's output (a second forward of G).
//
// Scales as the official: the U, V that G sees and outputs are 0..1; its L2 term is on them times
// 255^2; the gradient loss, the smoothness terms and D_t are on U, V times 255 (D_t's input is
// scaled by 255; the quadratic terms' weights carry 255^2); D_s takes 0..1.
#include <memory>

#include "host/networks/adversary.hpp"
#include "host/networks/discriminator.hpp"
#include "host/networks/generator.hpp"
#include "host/networks/loss_terms.hpp"
#include "host/nn/adam.hpp"
#include "host/nn/channels.hpp"
#include "host/nn/elementwise.hpp"
#include "host/nn/loss.hpp"
#include "host/nn/onehot.hpp"

namespace tuv {

// The paper's ablations (section 5): V1 = L2 + the spatial adversary; V2 = V1 + the smoothness
// terms and the temporal adversary; V3 = V2 here (its image terms come in phase 3). The
// supervised terms (L2, gradient loss, part cross-entropy) are in all three.
enum class Variant { V1, V2, V3 };

// B triplets, frame-major (items [0, B) frame t-1, [B, 2B) frame t, [2B, 3B) frame t+1).
struct TripletBatch {
  Tensor input;  // 3B x 27 x h x w: one-hot raw parts, raw U, V (3B x 2: U, V alone, the SMPL-style input)
  Tensor parts;  // 3B x 1 x h x w: the target's part index
  Tensor uv;     // 3B x 2 x h x w: the target's U, V
  Tensor real;   // 3B x 3 x h x w: "real" triplets (x, f(x), f(f(x))) of one target frame, I, U, V
                 // (Augment::realTriplets)
  Tensor image;  // 3B x 3 x h x w: the frames' colours (B, G, R in 0..1); empty without frames
};

// B x (3 C) x h x w: the three frames of a frame-major 3B x C x h x w batch side by side along
// the channels (t-1, t, t+1, as the official reshapes them for the triplet discriminators),
// times `scale`.
void framesSideBySide(TensorPool& pool, const Tensor& frames, double scale, Tensor& out);
// Its reverse for gradients: dFrames (3B x C) += scale times the pieces of dTriplet (B x 3C).
void accumulateFramesApart(TensorPool& pool, const Tensor& dTriplet, double scale, Tensor& dFrames);

// Each loss as a 1-element device tensor of the last step (download to read: progress lines).
struct PhaseOneLosses {
  Tensor l2, gradient, crossEntropy, temporalL2, spatialSmoothness, temporalSmoothness, secondOrderSmoothness;
  Tensor ganSpatial, ganTemporal;    // G's adversarial terms
  Tensor discSpatial, discTemporal;  // the discriminators' own (real + fake)
};

class PhaseOne {
 public:
  // G, D_s (2 channels in) and D_t (6 channels in); each gets its own Adam.
  // foregroundUvLoss: the U, V L2 counts only the pixels whose target is a body part; false:
  // every pixel, as the official.
  PhaseOne(TensorPool& pool, Generator& g, Discriminator& spatial, Discriminator& temporal, const AdamOptions& options,
           Variant variant, bool foregroundUvLoss = true);
  // One step on `batch`: every network's gradients and one Adam step each; generatorStep() then
  // temporalStep().
  void step(const TripletBatch& batch, const LossSchedule& schedule);
  // G and D_s from the same weights (the official's first session call): generatorGradients()
  // (G's and D_s's gradients, overwritten), then applyGenerator() (their Adam steps).
  void generatorStep(const TripletBatch& batch, const LossSchedule& schedule);
  void generatorGradients(const TripletBatch& batch, const LossSchedule& schedule);
  void applyGenerator();
  // D_t on the current G's output (its own session call): temporalGradients(), applyTemporal().
  // Nothing for V1.
  void temporalStep(const TripletBatch& batch);
  void temporalGradients(const TripletBatch& batch);
  void applyTemporal();
  const PhaseOneLosses& losses() const { return losses_; }
  int steps() const { return adamG_.steps(); }

  // Its optimizers by checkpoint prefix: "g.", "ds.", "dt.".
  std::vector<std::pair<std::string, Adam*>> optimizers() {
    return {{"g.", &adamG_}, {"ds.", &adamSpatial_}, {"dt.", &adamTemporal_}};
  }
  // Every network's weights ("g.", "ds.", "dt.") and Adam state ("adam.g.", ...) in a checkpoint
  // and back: load() refuses missing, extra or other-shaped tensors (InputError naming `file`),
  // and changes nothing then.
  void save(Checkpoint& checkpoint);
  void load(const Checkpoint& checkpoint, const fs::path& file);

 private:
  void realTriplets(const Tensor& real, Tensor& out);
  void firstFrameTerms(const Tensor& uv0, const Tensor& target0, const Tensor& logits0, const Tensor& parts0,
                       const Tensor* foreground0, const Tensor* ceWeight0, const LossSchedule& schedule, Tensor& dUv0,
                       Tensor& dLogits0);
  void tripletTerms(const Tensor& uv, const Tensor& logits, const LossSchedule& schedule, Tensor& dUv);
  void temporalL2Term(const TripletBatch& batch, const Tensor& uv, const Tensor* foreground,
                      const LossSchedule& schedule, Tensor& dUv);
  // The temporal smoothness of uv - reference under `mask`: its gradient x weight into dUv, its value.
  Tensor errorChange(const Tensor& uv, const Tensor& reference, const Tensor* mask, double weight, Tensor& dUv);
  Tensor rawCoverage(const Tensor& input);
  Tensor silhouetteWeight(const TripletBatch& batch, const Tensor& targetBackground, double extra);

  TensorPool& pool_;
  Generator& g_;
  Discriminator &spatial_, &temporal_;
  Variant variant_;
  bool foregroundUvLoss_;
  Adam adamG_, adamSpatial_, adamTemporal_;
  Channels channels_;
  Elementwise elementwise_;
  OneHot background_;  // one class: 1 where a target's part is 0
  SoftmaxCrossEntropy crossEntropy_;
  DistanceLoss l2_;
  UvGradientLoss gradient_;
  UvSmoothness spatialSmooth_, temporalSmooth_, secondSmooth_;
  UvSmoothness errorChange_;  // the temporal L2: temporal smoothness of G's error
  SmoothnessMask mask_;
  Adversary adversary_;
  PhaseOneLosses losses_;
};

}  // namespace tuv
