#pragma once
// The TemporalUV discriminators D_s, D_t, D_img (the official tools/net.py
// `discriminator`): a 4x4 convolution to C channels and ReLU; blocks of a 4x4 stride-2
// convolution without bias (DiscriminatorShape::kernel: 4, the official's, for both), batch norm (always batch
// statistics, as the official is_training=True; no learned scale) and ReLU; a per-pixel dense layer to one logit.
// forward() gives the logits: the sigmoid is in the loss (BceWithLogits), which is the stable form.
//
// The first convolution pads 2 on every side (out: H + 1), where the official TF "SAME" pads 1
// before and 2 after (out: H): this engine's padding is symmetric. The blocks then give the same
// sizes as the official (32 -> 16 -> 8 -> 4 -> 2).
#include <memory>
#include <vector>

#include "host/nn/activation.hpp"
#include "host/nn/batchnorm.hpp"
#include "host/nn/conv2d.hpp"
#include "host/nn/dense.hpp"
#include "host/nn/model.hpp"

namespace tuv {

struct DiscriminatorShape {
  int inputChannels = 2;  // D_s: U, V; D_t: a triplet of U, V (6); D_img: a triplet of RGB (9)
  int channels = 128;
  int blocks = 4;
  int kernel = 4;
};

class Discriminator : public Model {
 public:
  Discriminator(TensorPool& pool, const DiscriminatorShape& shape, uint64_t seed);

  std::vector<int64_t> outputShape(const Tensor& x) const;  // N x 1 x h x w
  // logits = D(x) before the sigmoid; keeps what backward() needs.
  void forward(const Tensor& x, Tensor& logits);
  // The parameters' gradients from dLogits for the last forward's input (overwritten, or added
  // to with Accumulate: D on real and on fake in one step); dx when given (G's gradient through D).
  void backward(const Tensor& dLogits, Tensor* dx, GradientMode mode = GradientMode::Overwrite);

  std::vector<std::pair<std::string, Tensor*>> namedParameters() override;
  std::vector<Tensor*> gradients() override;
  const DiscriminatorShape& shape() const { return shape_; }

 private:
  struct Block {
    std::unique_ptr<Conv2d> conv;
    std::unique_ptr<BatchNorm2d> norm;
    Tensor a, n, f;  // conv out, normalised, activated (the forward's, for backward)
  };
  TensorPool& pool_;
  DiscriminatorShape shape_;
  std::unique_ptr<Conv2d> input_;
  std::vector<Block> blocks_;
  std::unique_ptr<Dense> dense_;
  ActivationLayer relu_;
  const Tensor* x_ = nullptr;
  Tensor a0_, f0_;
};

// The forward in double, for the tests: `weights` in namedParameters() order.
std::vector<double> discriminatorReference(const DiscriminatorShape& shape,
                                           const std::vector<std::vector<double>>& weights,
                                           const std::vector<double>& x, int n, int h, int w);

}  // namespace tuv
