#include "host/networks/discriminator.hpp"

#include "host/core/errors.hpp"
#include "host/nn/init.hpp"
#include "host/nn/layer_shapes.hpp"

namespace tuv {

namespace {
// The official layers' batch norm (tools/ops.py batchnorm: decay 0.9, epsilon 1e-3, scale=False).
BatchNormOptions officialNorm() {
  BatchNormOptions o;
  o.learnScale = false;
  return o;
}

// Pads of the official 4x4 (2 and 1) for any kernel: the input keeps H + 1 (an even kernel) or
// H, each block halves it (rounded up).
Conv2dShape inputConv(const DiscriminatorShape& s) {
  return {s.inputChannels, s.channels, s.kernel, 1, s.kernel / 2, true};
}
Conv2dShape blockConv(const DiscriminatorShape& s) {
  return {s.channels, s.channels, s.kernel, 2, (s.kernel - 1) / 2, false};
}

void xavier(Conv2d& conv, uint64_t seed) {
  const Conv2dShape& s = conv.shape();
  const int64_t taps = int64_t(s.kernel) * s.kernel;
  conv.weight.upload(xavierUniform(conv.weight.shape(), s.inChannels * taps, s.outChannels * taps, seed).data);
}

std::vector<int64_t> sized(int64_t n, int c, int h, int w) { return {n, c, h, w}; }
}  // namespace

Discriminator::Discriminator(TensorPool& pool, const DiscriminatorShape& shape, uint64_t seed)
    : pool_(pool), shape_(shape), relu_(pool.device(), Activation::ReLU) {
  if (shape.inputChannels < 1 || shape.channels < 1 || shape.blocks < 0 || shape.kernel < 2)
    throw Error("discriminator: channels >= 1, blocks >= 0 and a kernel of at least 2 expected");
  uint64_t layer = seed;
  input_ = std::make_unique<Conv2d>(pool, inputConv(shape));
  xavier(*input_, layer++);
  for (int b = 0; b < shape.blocks; ++b) {
    Block block;
    block.conv = std::make_unique<Conv2d>(pool, blockConv(shape));
    xavier(*block.conv, layer++);
    block.norm = std::make_unique<BatchNorm2d>(pool, shape.channels, officialNorm());
    blocks_.push_back(std::move(block));
  }
  dense_ = std::make_unique<Dense>(pool, shape.channels, 1, DenseMode::PerPixel);
  dense_->initialise(layer++);
}

std::vector<std::pair<std::string, Tensor*>> Discriminator::namedParameters() {
  std::vector<std::pair<std::string, Tensor*>> p{{"input.weight", &input_->weight}, {"input.bias", &input_->bias}};
  for (size_t b = 0; b < blocks_.size(); ++b) {
    p.emplace_back("block" + std::to_string(b) + ".conv.weight", &blocks_[b].conv->weight);
    p.emplace_back("block" + std::to_string(b) + ".norm.beta", &blocks_[b].norm->beta);
  }
  p.emplace_back("dense.weight", &dense_->weight);
  p.emplace_back("dense.bias", &dense_->bias);
  return p;
}

std::vector<Tensor*> Discriminator::gradients() {
  std::vector<Tensor*> g{&input_->dWeight, &input_->dBias};
  for (Block& b : blocks_) {
    g.push_back(&b.conv->dWeight);
    g.push_back(&b.norm->dBeta);
  }
  g.push_back(&dense_->dWeight);
  g.push_back(&dense_->dBias);
  return g;
}

std::vector<int64_t> Discriminator::outputShape(const Tensor& x) const {
  std::vector<int64_t> s = input_->outputShape(x);
  for (int b = 0; b < shape_.blocks; ++b) {
    const Conv2dShape c = blockConv(shape_);
    if (s[2] + 2 * c.pad < c.kernel || s[3] + 2 * c.pad < c.kernel)
      throw Error("discriminator: input of shape " + shapeText(x.shape()) + " is too small for its blocks");
    s[2] = c.outputSize(int(s[2]));
    s[3] = c.outputSize(int(s[3]));
  }
  s[1] = 1;
  return s;
}

void Discriminator::forward(const Tensor& x, Tensor& logits) {
  requireShape(logits, outputShape(x), "discriminator", "output");
  x_ = &x;
  a0_ = Tensor(pool_, input_->outputShape(x));
  f0_ = Tensor(pool_, a0_.shape());
  input_->forward(x, a0_);
  relu_.forward(a0_, f0_);
  const Tensor* f = &f0_;
  for (Block& b : blocks_) {
    b.a = Tensor(pool_, b.conv->outputShape(*f));
    b.n = Tensor(pool_, b.a.shape());
    b.f = Tensor(pool_, b.a.shape());
    b.conv->forward(*f, b.a);
    b.norm->forward(b.a, b.n);
    relu_.forward(b.n, b.f);
    f = &b.f;
  }
  dense_->forward(*f, logits);
}

void Discriminator::backward(const Tensor& dLogits, Tensor* dx, GradientMode mode) {
  if (!x_) throw Error("discriminator: backward before forward");
  if (dx) requireShape(*dx, x_->shape(), "discriminator", "input gradient");
  const Tensor& last = blocks_.empty() ? f0_ : blocks_.back().f;
  Tensor df(pool_, last.shape());
  dense_->backward(last, dLogits, df, mode);
  for (size_t i = blocks_.size(); i-- > 0;) {
    Block& b = blocks_[i];
    const Tensor& in = i == 0 ? f0_ : blocks_[i - 1].f;
    Tensor dn(pool_, b.n.shape()), da(pool_, b.a.shape()), dIn(pool_, in.shape());
    relu_.backward(b.n, df, dn);
    b.norm->backward(b.a, dn, da, mode);
    b.conv->backward(in, da, &dIn, mode);
    df = std::move(dIn);
  }
  Tensor da0(pool_, a0_.shape());
  relu_.backward(a0_, df, da0);
  input_->backward(*x_, da0, dx, mode);
}

std::vector<double> discriminatorReference(const DiscriminatorShape& s, const std::vector<std::vector<double>>& weights,
                                           const std::vector<double>& x, int n, int h, int w) {
  auto relu = [](std::vector<double> v) {
    for (double& e : v) e = std::max(e, 0.0);
    return v;
  };
  const Conv2dShape first = inputConv(s), block = blockConv(s);
  std::vector<double> f = relu(conv2dReference(x, n, h, w, first, weights[0], weights[1]));
  h = first.outputSize(h);
  w = first.outputSize(w);
  const std::vector<double> ones(s.channels, 1.0);
  for (int b = 0; b < s.blocks; ++b) {
    const std::vector<double> a = conv2dReference(f, n, h, w, block, weights[2 + 2 * b], {});
    h = block.outputSize(h);
    w = block.outputSize(w);
    const std::vector<int64_t> shape = sized(n, s.channels, h, w);
    f = relu(batchNormReference(a, shape, ones, weights[3 + 2 * b], batchStatisticsReference(a, shape),
                                officialNorm().epsilon));
  }
  const size_t dense = 2 + 2 * size_t(s.blocks);
  return denseReference(f, n, int64_t(h) * w, weights[dense], weights[dense + 1]);
}

}  // namespace tuv
