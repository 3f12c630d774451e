#include "host/networks/phase_two.hpp"

#include "host/core/errors.hpp"
#include "host/nn/layer_shapes.hpp"

namespace tuv {

namespace {
constexpr int kParts = 25;
constexpr double kColourScale = 255;  // the official images and T_o are 0..255
}  // namespace

PhaseTwo::PhaseTwo(TensorPool& pool, Generator& g, Discriminator& image, const Tensor& texture,
                   const AtlasLayout& atlas, const AdamOptions& options)
    : pool_(pool),
      g_(g),
      d_(image),
      texture_(texture),
      render_(pool, atlas),
      adam_(pool, options, image.parameters()),
      channels_(pool.device()),
      elementwise_(pool.device()),
      parts_(pool.device()),
      bce_(pool) {
  if (image.shape().inputChannels != 3 * kRenderChannels)
    throw Error("phase two: D_img takes 9 channels (a triplet of B, G, R)");
  mask_ = pool.device().kernel("nn_phase_two.cl", "nn_mask_by_real");
}

void PhaseTwo::step(const TripletBatch& batch) {
  const Nchw s = nchwOf(batch.input, "phase two", "input");
  if (s.n % 3 != 0 || s.n == 0) throw Error("phase two: a batch of whole triplets (3B items) expected");
  if (batch.image.count() == 0) throw Error("phase two: a batch with the frames' colours expected (addFrames)");
  requireShape(batch.image, {s.n, kRenderChannels, s.h, s.w}, "phase two", "frames");
  const int64_t b = s.n / 3;
  auto shaped = [&](int64_t items, int channels) { return std::vector<int64_t>{items, channels, s.h, s.w}; };
  Tensor out(pool_, shaped(s.n, kParts + 2)), logits(pool_, shaped(s.n, kParts)), uv(pool_, shaped(s.n, 2));
  Tensor parts(pool_, shaped(s.n, 1)), rendered(pool_, shaped(s.n, kRenderChannels));
  g_.forward(batch.input, out);
  channels_.split(out, {&logits, &uv});
  parts_.partsFromLogits(logits, parts);
  render_.forward(uv, parts, texture_, rendered);

  Tensor real(pool_, shaped(b, 3 * kRenderChannels));
  fake_ = Tensor(pool_, real.shape());
  framesSideBySide(pool_, batch.image, kColourScale, real);
  framesSideBySide(pool_, rendered, kColourScale, fake_);
  const int count = static_cast<int>(b * s.h * s.w);
  setArgs(mask_, real.buffer(), 3 * kRenderChannels, s.h * s.w, count, fake_.buffer());
  launch(pool_.device().queue(), mask_, count, kLayerLocal);

  // D_img's loss: real 1, fake 0, from the same weights.
  Tensor logitsReal(pool_, d_.outputShape(real)), logitsFake(pool_, d_.outputShape(real));
  Tensor dReal(pool_, logitsReal.shape()), dFake(pool_, logitsFake.shape());
  d_.forward(real, logitsReal);
  Tensor lossReal = bce_.forward(logitsReal, 1);
  bce_.backward(logitsReal, 1, 1, dReal);
  d_.backward(dReal, nullptr, GradientMode::Overwrite);
  d_.forward(fake_, logitsFake);
  Tensor lossFake = bce_.forward(logitsFake, 0);
  bce_.backward(logitsFake, 0, 1, dFake);
  d_.backward(dFake, nullptr, GradientMode::Accumulate);
  loss_ = Tensor(pool_, lossReal.shape());
  elementwise_.add(lossReal, lossFake, loss_);
  adam_.step(d_.gradients());
}

}  // namespace tuv
