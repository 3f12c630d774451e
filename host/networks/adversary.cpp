#include "host/networks/adversary.hpp"

namespace tuv {

Tensor Adversary::term(Discriminator& d, const Tensor& x, double label, double weight, Tensor* dx, GradientMode mode) {
  Tensor logits(pool_, d.outputShape(x)), dLogits(pool_, d.outputShape(x));
  d.forward(x, logits);
  Tensor loss = bce_.forward(logits, label);
  bce_.backward(logits, label, weight, dLogits);
  d.backward(dLogits, dx, mode);
  return loss;
}

void Adversary::discriminatorLoss(Discriminator& d, const Tensor& real, const Tensor& fake, Tensor& loss) {
  Tensor onReal = term(d, real, 1, 1, nullptr, GradientMode::Overwrite);
  Tensor onFake = term(d, fake, 0, 1, nullptr, GradientMode::Accumulate);
  loss = Tensor(pool_, onReal.shape());
  elementwise_.add(onReal, onFake, loss);
}

}  // namespace tuv
