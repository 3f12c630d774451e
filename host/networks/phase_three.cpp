#include "host/networks/phase_three.hpp"

#include "host/nn/layer_shapes.hpp"

namespace tuv {

namespace {}

PhaseThree::PhaseThree(TensorPool& pool, Generator& g, PhaseOne& one, ImageTerms& image, const AdamOptions& options,
                       double gradientFloor)
    : pool_(pool),
      g_(g),
      one_(one),
      image_(image),
      adamImage_(pool, options, g.parameters()),
      gradientFloor_(gradientFloor),
      channels_(pool.device()),
      elementwise_(pool.device()) {}

void PhaseThree::step(const TripletBatch& batch, const LossSchedule& schedule) {
  one_.generatorStep(batch, schedule);
  imageGradients(batch, schedule);
  applyImage();
  one_.temporalStep(batch);
}

void PhaseThree::imageGradients(const TripletBatch& batch, const LossSchedule& schedule) {
  const Nchw s = nchwOf(batch.input, "phase three", "input");
  auto shaped = [&](int channels) { return std::vector<int64_t>{s.n, channels, s.h, s.w}; };
  Tensor out(pool_, shaped(kPartClasses + 2)), dLogits(pool_, shaped(kPartClasses)), dUv(pool_, shaped(2));
  Tensor dOut(pool_, out.shape());
  g_.forward(batch.input, out);
  image_.render(batch, out);
  image_.generatorGradient(schedule, dUv);
  dLogits.fill(0);  // the parts are an argmax: no gradient (see ImageTerms)
  channels_.concat({&dLogits, &dUv}, dOut);
  g_.backward(dOut, nullptr);
  image_.discriminatorGradients();  // on the same render, from D_img's weights before its step
}

void PhaseThree::applyImage() {
  for (Tensor* gradient : g_.gradients()) elementwise_.zeroBelow(*gradient, gradientFloor_);
  adamImage_.step(g_.gradients());
  image_.applyDiscriminator();
}

double PhaseThree::keptFraction() {
  // G's gradients still hold the image step's: D_t's step after it leaves them alone.
  size_t kept = 0, all = 0;
  for (Tensor* gradient : g_.gradients())
    for (float v : gradient->download()) {
      kept += v != 0;
      ++all;
    }
  return all ? double(kept) / all : 0;
}

}  // namespace tuv
