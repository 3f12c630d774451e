#include "host/networks/generator.hpp"

#include <algorithm>
#include <cmath>

#include "host/core/errors.hpp"
#include "host/nn/init.hpp"
#include "host/nn/layer_shapes.hpp"

namespace tuv {

namespace {
// Xavier-uniform weights and a zero bias, the official conv2's xavier_initializer (seed + i for
// layer i, so that every layer draws its own values).
std::unique_ptr<Conv2d> makeConv(TensorPool& pool, int in, int out, int kernel, uint64_t seed) {
  auto conv = std::make_unique<Conv2d>(pool, Conv2dShape{in, out, kernel, 1, kernel / 2, true});
  const int64_t taps = int64_t(kernel) * kernel;
  conv->weight.upload(xavierUniform(conv->weight.shape(), in * taps, out * taps, seed).data);
  return conv;
}
}  // namespace

int64_t GeneratorShape::parameterCount() const {
  const int64_t taps = int64_t(kernel) * kernel;
  const int64_t block = 2 * (taps * channels * channels + channels);
  return taps * inputChannels() * channels + channels + blocks * block + taps * channels * outputChannels() +
         outputChannels();
}

GeneratorShape GeneratorShape::paper() { return {}; }

std::vector<int> contextOffsets(int context) {
  std::vector<int> offsets{0};
  for (int d = 1; d <= context; ++d) offsets.push_back(-d);
  for (int d = 1; d <= context; ++d) offsets.push_back(d);
  return offsets;
}

GeneratorShape GeneratorShape::cpu() {
  GeneratorShape s;
  s.channels = 32;
  s.blocks = 6;
  s.kernel = 5;
  return s;
}

Generator::Generator(TensorPool& pool, const GeneratorShape& shape, uint64_t seed)
    : pool_(pool),
      shape_(shape),
      leaky_(pool.device(), Activation::LeakyReLU, shape.slope),
      tanh_(pool.device(), Activation::Tanh),
      channels_(pool.device()),
      add_(pool.device()) {
  if (shape.parts < 1 || shape.channels < 1 || shape.blocks < 0 || shape.kernel < 1 || shape.kernel % 2 == 0 ||
      !(shape.partSkip >= 0) || (!shape.partsIn && shape.partSkip != 0) || shape.context < 0 ||
      (shape.meanBase && (shape.context < 1 || !shape.partsIn)))
    throw Error(
        "generator: parts >= 1, channels >= 1, blocks >= 0, an odd kernel, a part skip >= 0 (0 without parts in "
        "the input), a context >= 0 and a mean base only with context and parts in expected");
  if (shape.meanBase) mean_ = std::make_unique<ContextMean>(pool.device(), 2 * shape.context + 1, shape.parts);
  uint64_t layer = seed;
  input_ = makeConv(pool, shape.inputChannels(), shape.channels, shape.kernel, layer++);
  for (int b = 0; b < shape.blocks; ++b) {
    Block block;
    block.first = makeConv(pool, shape.channels, shape.channels, shape.kernel, layer++);
    block.second = makeConv(pool, shape.channels, shape.channels, shape.kernel, layer++);
    blocks_.push_back(std::move(block));
  }
  output_ = makeConv(pool, shape.channels, shape.outputChannels(), shape.kernel, layer++);
}

void Generator::zeroUvResidual() {
  HostTensor w = output_->weight.toHost();  // out x in x K x K: the U, V rows are the last two
  const size_t row = w.data.size() / shape_.outputChannels();
  std::fill(w.data.begin() + size_t(shape_.parts) * row, w.data.end(), 0.0f);
  output_->weight.upload(w.data);
}

std::vector<std::pair<std::string, Tensor*>> Generator::namedParameters() {
  std::vector<std::pair<std::string, Tensor*>> p;
  auto add = [&](const std::string& name, Conv2d& c) {
    p.emplace_back(name + ".weight", &c.weight);
    p.emplace_back(name + ".bias", &c.bias);
  };
  add("input", *input_);
  for (size_t b = 0; b < blocks_.size(); ++b) {
    add("block" + std::to_string(b) + ".conv1", *blocks_[b].first);
    add("block" + std::to_string(b) + ".conv2", *blocks_[b].second);
  }
  add("output", *output_);
  return p;
}

std::vector<Tensor*> Generator::gradients() {
  std::vector<Tensor*> g;
  auto add = [&](Conv2d& c) {
    g.push_back(&c.dWeight);
    g.push_back(&c.dBias);
  };
  add(*input_);
  for (Block& b : blocks_) {
    add(*b.first);
    add(*b.second);
  }
  add(*output_);
  return g;
}

std::vector<int64_t> Generator::withChannels(const Tensor& like, int channels) const {
  std::vector<int64_t> s = like.shape();
  s[1] = channels;
  return s;
}

void Generator::forward(const Tensor& in, Tensor& out) {
  const Nchw s = nchwOf(in, "generator", "input");
  if (s.c != shape_.inputChannels())
    throw Error("generator: input of shape " + shapeText(in.shape()) + " has not " +
                std::to_string(shape_.inputChannels()) + " channels (" + (shape_.partsIn ? "25 parts, " : "") + "U, V" +
                (shape_.context > 0 ? " of " + std::to_string(2 * shape_.context + 1) + " frames" : "") + ")");
  requireShape(out, withChannels(in, shape_.outputChannels()), "generator", "output");
  in_ = &in;
  const std::vector<int64_t> features = withChannels(in, shape_.channels);
  a0_ = Tensor(pool_, features);
  features_.clear();
  features_.emplace_back(pool_, features);
  input_->forward(in, a0_);
  leaky_.forward(a0_, features_[0]);
  for (Block& b : blocks_) {
    const Tensor& x = features_.back();
    b.a1 = Tensor(pool_, features);
    b.b1 = Tensor(pool_, features);
    b.a2 = Tensor(pool_, features);
    Tensor y(pool_, features);
    b.first->forward(x, b.a1);
    leaky_.forward(b.a1, b.b1);
    b.second->forward(b.b1, b.a2);
    leaky_.forward(b.a2, y);
    add_.add(y, x, y);
    features_.push_back(std::move(y));
  }
  z_ = Tensor(pool_, withChannels(in, shape_.outputChannels()));
  output_->forward(features_.back(), z_);
  // Parts: the logits, plus partSkip x the input's body parts (its background gives no prior: G
  // decides there); U, V: tanh of the rest plus the input's U, V.
  zParts_ = Tensor(pool_, withChannels(in, shape_.parts));
  zUv_ = Tensor(pool_, withChannels(in, 2));
  channels_.split(z_, {&zParts_, &zUv_});
  Tensor uv(pool_, zUv_.shape());
  tanh_.forward(zUv_, uv);
  Tensor inParts, neighbours;
  splitInput(in, inParts, base_, neighbours);
  if (mean_) mean_->forward(in, base_);
  add_.add(uv, base_, uv);
  if (shape_.partSkip != 0) accumulateBodyParts(zParts_, inParts);  // backward reads only its shape
  channels_.concat({&zParts_, &uv}, out);
}

void Generator::splitInput(const Tensor& in, Tensor& parts, Tensor& uv, Tensor& neighbours) {
  std::vector<Tensor*> pieces;
  if (shape_.partsIn) {
    parts = Tensor(pool_, withChannels(in, shape_.parts));
    pieces.push_back(&parts);
  }
  uv = Tensor(pool_, withChannels(in, 2));
  pieces.push_back(&uv);
  if (shape_.context > 0) {
    neighbours = Tensor(pool_, withChannels(in, shape_.inputChannels() - shape_.frameChannels()));
    pieces.push_back(&neighbours);
  }
  if (pieces.size() == 1) {  // U, V alone: a copy
    channels_.concat({&in}, uv);
    return;
  }
  channels_.split(in, pieces);
}

void Generator::accumulateBodyParts(Tensor& parts, const Tensor& from) {
  Tensor background(pool_, withChannels(parts, 1)), body(pool_, withChannels(parts, shape_.parts - 1)),
      fromBackground(pool_, background.shape()), fromBody(pool_, body.shape());
  channels_.split(parts, {&background, &body});
  channels_.split(from, {&fromBackground, &fromBody});
  add_.accumulate(body, fromBody, shape_.partSkip);
  channels_.concat({&background, &body}, parts);
}

void Generator::backward(const Tensor& dOut, Tensor* dIn) {
  if (!in_) throw Error("generator: backward before forward");
  requireShape(dOut, z_.shape(), "generator", "output gradient");
  if (dIn) requireShape(*dIn, in_->shape(), "generator", "input gradient");
  Tensor dParts(pool_, zParts_.shape()), dUv(pool_, zUv_.shape()), dzUv(pool_, zUv_.shape()), dz(pool_, z_.shape());
  channels_.split(dOut, {&dParts, &dUv});
  tanh_.backward(zUv_, dUv, dzUv);
  channels_.concat({&dParts, &dzUv}, dz);
  const std::vector<int64_t> features = a0_.shape();
  Tensor dh(pool_, features), dx(pool_, features), da(pool_, features), db(pool_, features);
  output_->backward(features_.back(), dz, &dh);
  for (size_t i = blocks_.size(); i-- > 0;) {
    // y = leaky(a2) + x: dh reaches x through the skip and through the two convolutions.
    Block& b = blocks_[i];
    leaky_.backward(b.a2, dh, da);
    b.second->backward(b.b1, da, &db);
    leaky_.backward(b.a1, db, da);
    b.first->backward(features_[i], da, &dx);
    add_.add(dx, dh, dh);
  }
  leaky_.backward(a0_, dh, da);
  input_->backward(*in_, da, dIn);
  if (!dIn) return;
  // Frame t's U, V (the frames' of its mean with meanBase; and, through the part skip, its body
  // parts) also reach the output directly.
  if (mean_) mean_->backwardAccumulate(*in_, dUv, *dIn);
  Tensor dInParts, dInUv, dNeighbours;
  splitInput(*dIn, dInParts, dInUv, dNeighbours);
  if (!mean_) add_.add(dInUv, dUv, dInUv);
  if (shape_.partSkip != 0) accumulateBodyParts(dInParts, dParts);
  std::vector<const Tensor*> pieces;
  if (shape_.partsIn) pieces.push_back(&dInParts);
  pieces.push_back(&dInUv);
  if (shape_.context > 0) pieces.push_back(&dNeighbours);
  channels_.concat(pieces, *dIn);
}

std::vector<double> generatorReference(const GeneratorShape& s, const std::vector<std::vector<double>>& weights,
                                       const std::vector<double>& x, int n, int h, int w) {
  const size_t plane = size_t(h) * w;
  auto conv = [&](const std::vector<double>& in, size_t layer, int cin, int cout) {
    return conv2dReference(in, n, h, w, {cin, cout, s.kernel, 1, s.kernel / 2, true}, weights[2 * layer],
                           weights[2 * layer + 1]);
  };
  auto leaky = [&](std::vector<double> v) {
    for (double& e : v) e = activationReference(Activation::LeakyReLU, s.slope, e);
    return v;
  };
  std::vector<double> f = leaky(conv(x, 0, s.inputChannels(), s.channels));
  for (int b = 0; b < s.blocks; ++b) {
    const std::vector<double> y =
        leaky(conv(leaky(conv(f, 1 + 2 * b, s.channels, s.channels)), 2 + 2 * b, s.channels, s.channels));
    for (size_t i = 0; i < f.size(); ++i) f[i] += y[i];
  }
  std::vector<double> out = conv(f, 1 + 2 * size_t(s.blocks), s.channels, s.outputChannels());
  const size_t outC = s.outputChannels(), inC = s.inputChannels(), frameC = s.frameChannels();
  const std::vector<double> mean =
      s.meanBase ? contextMeanReference(x, n, int(plane), 2 * s.context + 1, s.parts) : std::vector<double>();
  for (size_t i = 0; i < out.size(); ++i) {
    const size_t image = i / plane / outC, c = i / plane % outC, p = i % plane;
    // U, V: the last two channels of the output and of frame t's input; the parts (with parts in):
    // the first of both
    auto in = [&](size_t channel) { return x[(image * inC + channel) * plane + p]; };
    if (c >= size_t(s.parts))
      out[i] =
          std::tanh(out[i]) + (s.meanBase ? mean[(image * 2 + c - s.parts) * plane + p] : in(c - s.parts + frameC - 2));
    else if (c > 0 && s.partsIn)
      out[i] += s.partSkip * in(c);
  }
  return out;
}

}  // namespace tuv
