#pragma once
// What every phase does with a discriminator D: G's adversarial term, BCE(D(fake), 1)
// times its weight, with its gradient into the fake input; and D's own loss, BCE(D(real), 1) +
// BCE(D(fake), 0), both from D's current weights, with D's gradients of it. The sigmoid is in the
// loss (BceWithLogits), as the official sigmoid_cross_entropy_with_logits.
#include "host/networks/discriminator.hpp"
#include "host/nn/elementwise.hpp"
#include "host/nn/loss.hpp"

namespace tuv {

class Adversary {
 public:
  explicit Adversary(TensorPool& pool) : pool_(pool), elementwise_(pool.device()), bce_(pool) {}
  // BCE(D(x), label) as a 1-element tensor; weight times its gradient into dx when given; D's
  // parameter gradients overwritten or added to (`mode`).
  Tensor term(Discriminator& d, const Tensor& x, double label, double weight, Tensor* dx,
              GradientMode mode = GradientMode::Overwrite);
  // D's loss (real 1, fake 0) into `loss`, D's gradients of it overwritten.
  void discriminatorLoss(Discriminator& d, const Tensor& real, const Tensor& fake, Tensor& loss);

 private:
  TensorPool& pool_;
  Elementwise elementwise_;
  BceWithLogits bce_;
};

}  // namespace tuv
