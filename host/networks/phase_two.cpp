#include "host/networks/phase_two.hpp"

#include "host/core/errors.hpp"
#include "host/nn/layer_shapes.hpp"

namespace tuv {

namespace {
constexpr double kColourScale = 255;  // the official images and T_o are 0..255
}  // namespace

ImageTerms::ImageTerms(TensorPool& pool, Discriminator& image, const Tensor& texture, const AtlasLayout& atlas,
                       const AdamOptions& options)
    : pool_(pool),
      d_(image),
      texture_(texture),
      render_(pool, atlas),
      adam_(pool, options, image.parameters()),
      channels_(pool.device()),
      elementwise_(pool.device()),
      parts_(pool.device()),
      adversary_(pool),
      l2_(pool, Distance::L2),
      temporal_(pool, Smoothness::Temporal) {
  if (image.shape().inputChannels != 3 * kRenderChannels)
    throw Error("image terms: D_img takes 9 channels (a triplet of B, G, R)");
  mask_ = pool.device().kernel("nn_phase_two.cl", "nn_mask_by_real");
}

void ImageTerms::mask(Tensor& x) {
  const Nchw s = nchwOf(real_, "image terms", "real triplet");
  const int count = static_cast<int>(s.n * s.h * s.w);
  setArgs(mask_, real_.buffer(), 3 * kRenderChannels, static_cast<int>(s.h * s.w), count, x.buffer());
  launch(pool_.device().queue(), mask_, count, kLayerLocal);
}

void maskByRealReference(const std::vector<double>& real, int channels, int plane, std::vector<double>& fake) {
  const size_t items = real.size() / (size_t(channels) * plane);
  for (size_t b = 0; b < items; ++b)
    for (int p = 0; p < plane; ++p) {
      auto at = [&](int c) { return (b * channels + c) * plane + p; };
      bool any = false;
      for (int c = 0; c < channels; ++c) any = any || real[at(c)] > 0;
      if (!any)
        for (int c = 0; c < channels; ++c) fake[at(c)] = 0;
    }
}

void ImageTerms::render(const TripletBatch& batch, const Tensor& out) {
  const Nchw s = nchwOf(batch.input, "image terms", "input");
  if (s.n % 3 != 0 || s.n == 0) throw Error("image terms: a batch of whole triplets (3B items) expected");
  if (batch.image.count() == 0) throw Error("image terms: a batch with the frames' colours expected (addFrames)");
  requireShape(batch.image, {s.n, kRenderChannels, s.h, s.w}, "image terms", "frames");
  requireShape(out, {s.n, kPartClasses + 2, s.h, s.w}, "image terms", "G's output");
  auto shaped = [&](int64_t items, int channels) { return std::vector<int64_t>{items, channels, s.h, s.w}; };
  Tensor logits(pool_, shaped(s.n, kPartClasses));
  uv_ = Tensor(pool_, shaped(s.n, 2));
  partMap_ = Tensor(pool_, shaped(s.n, 1));
  frames_ = Tensor(pool_, shaped(s.n, kRenderChannels));
  channels_.split(out, {&logits, &uv_});
  parts_.partsFromLogits(logits, partMap_);
  render_.forward(uv_, partMap_, texture_, frames_);
  real_ = Tensor(pool_, shaped(s.n / 3, 3 * kRenderChannels));
  fake_ = Tensor(pool_, real_.shape());
  framesSideBySide(pool_, batch.image, kColourScale, real_);
  framesSideBySide(pool_, frames_, kColourScale, fake_);
  mask(fake_);
}

void ImageTerms::generatorGradient(const LossSchedule& schedule, Tensor& dUv) {
  const double l2Weight = schedule[Term::ImageL2];
  // The masked triplet against the real one, and the unmasked renders of consecutive frames.
  Tensor dFake(pool_, fake_.shape());
  imageL2_ = l2_.forward(fake_, real_);
  l2_.backward(fake_, real_, nullptr, l2Weight, dFake);
  Tensor dGan(pool_, fake_.shape());
  ganImage_ = adversary_.term(d_, fake_, 1, schedule[Term::ImageGan], &dGan);
  elementwise_.accumulate(dFake, dGan);
  mask(dFake);  // fake = mask * render: no gradient where the real frames are black
  // dRendered (3B x 3, 0..1 units): the triplet's pieces times 255, plus the temporal term's.
  Tensor scaled(pool_, frames_.shape()), dFrames(pool_, frames_.shape());
  elementwise_.scale(frames_, kColourScale, scaled);
  Tensor temporal = temporal_.forward(scaled);
  temporal_.backward(scaled, nullptr, l2Weight * kColourScale, dFrames);
  elementwise_.accumulate(imageL2_, temporal);
  accumulateFramesApart(pool_, dFake, kColourScale, dFrames);
  Tensor dTexture(pool_, texture_.shape());  // T_o is fixed
  render_.backward(uv_, partMap_, texture_, dFrames, dUv, dTexture);
}

void ImageTerms::discriminatorStep() {
  discriminatorGradients();
  applyDiscriminator();
}

void ImageTerms::discriminatorGradients() { adversary_.discriminatorLoss(d_, real_, fake_, loss_); }

void ImageTerms::applyDiscriminator() { adam_.step(d_.gradients()); }

void PhaseTwo::step(const TripletBatch& batch) {
  gradients(batch);
  image_.applyDiscriminator();
}

void PhaseTwo::gradients(const TripletBatch& batch) {
  const Nchw s = nchwOf(batch.input, "phase two", "input");
  Tensor out(pool_, {s.n, kPartClasses + 2, s.h, s.w});
  g_.forward(batch.input, out);
  image_.render(batch, out);
  image_.discriminatorGradients();
}

}  // namespace tuv
