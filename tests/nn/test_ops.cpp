// The nn ops checked from one table (ggml's test-backend-ops is the model). Each case gives an
// op's inputs, its run on the device and its C++ reference, forward and backward, for the loss
// L = dy . y with a random dy; checkOp() measures every case the same way:
//   1. the device's y against the reference's forward,
//   2. the device's dL/d of every input it differentiates against the reference's backward,
//   3. the reference's backward against central differences of the reference's L (and not all 0).
// The device is measured norm-relative (worstNormRelative: sums of many terms cancel near 0) or,
// for ops of one rounding a value, value by value (worstRelative, floor 1e-3); the differences
// value by value. A case's limits are the accuracy its arithmetic allows (a copy: 0).
// An op's other properties (refusals, modes, the same bits every run) stay in its own file.
#include <catch2/catch.hpp>

#include <algorithm>
#include <functional>
#include <random>

#include "host/nn/activation.hpp"
#include "host/nn/batchnorm.hpp"
#include "host/nn/channels.hpp"
#include "host/nn/conv2d.hpp"
#include "host/nn/dense.hpp"
#include "host/nn/elementwise.hpp"
#include "host/nn/render.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/conv_cases.hpp"
#include "tests/nn/layer_checks.hpp"
#include "tests/nn/render_inputs.hpp"

namespace tuv::test {

namespace {
using Values = std::vector<std::vector<double>>;  // one per input, in OpCase::inputs' order

struct OpInput {
  std::string name;
  std::vector<int64_t> shape;
  std::vector<double> values;  // float-representable: the device sees the same
  bool differentiable = true;  // false: indices, masks (no gradient; no differences)
  double step = 1e-5;          // of the central differences
};
enum class Measure { NormRelative, Relative };

struct OpCase {
  std::string name;
  std::vector<OpInput> inputs;
  // y and, per input, dL/d it (empty: the device has no backward for it), from the device.
  std::function<std::pair<std::vector<double>, Values>(TensorPool&, const std::vector<Tensor>& inputs,
                                                       const Tensor& dy)>
      device;
  std::function<std::vector<double>(const Values& inputs)> forward;
  std::function<Values(const Values& inputs, const std::vector<double>& dy)> backward;
  std::vector<int64_t> outputShape;
  Measure measure = Measure::NormRelative, gradientMeasure = Measure::NormRelative;  // y's, the gradients'
  double deviceLimit = 1e-5, differenceLimit = 1e-3;
  size_t stride = 1;  // central differences at every stride-th value of each input
};

double measured(Measure m, const std::vector<double>& got, const std::vector<double>& want) {
  return m == Measure::Relative ? worstRelative(got, want) : worstNormRelative(got, want);
}

void checkOp(const OpCase& c) {
  TensorPool pool(testDevice());
  std::vector<Tensor> inputs;
  Values values;
  for (const OpInput& in : c.inputs) {
    inputs.push_back(Tensor::fromHost(pool, {in.shape, std::vector<float>(in.values.begin(), in.values.end())}));
    values.push_back(in.values);
  }
  const std::vector<double> y = c.forward(values);
  const std::vector<double> dy = toDouble(randomFloats(y.size(), 97));
  const Tensor dyDevice = Tensor::fromHost(pool, {c.outputShape, std::vector<float>(dy.begin(), dy.end())});
  const auto [deviceY, deviceGradients] = c.device(pool, inputs, dyDevice);
  const Values gradients = c.backward(values, dy);
  NamedErrors device{{"y", measured(c.measure, deviceY, y)}}, differences;
  for (size_t k = 0; k < c.inputs.size(); ++k) {
    if (!c.inputs[k].differentiable) continue;
    if (!deviceGradients[k].empty())
      device.push_back({"dL/d" + c.inputs[k].name, measured(c.gradientMeasure, deviceGradients[k], gradients[k])});
    std::vector<double> numeric, analytic;
    Values at = values;
    for (size_t i = 0; i < at[k].size(); i += c.stride) {
      const double keep = at[k][i], h = c.inputs[k].step;
      at[k][i] = keep + h;
      const double up = dot(dy, c.forward(at));
      at[k][i] = keep - h;
      const double down = dot(dy, c.forward(at));
      at[k][i] = keep;
      numeric.push_back((up - down) / (2 * h));
      analytic.push_back(gradients[k][i]);
    }
    differences.push_back({"dL/d" + c.inputs[k].name, worstRelative(numeric, analytic)});
    INFO(c.name << ": dL/d" << c.inputs[k].name << " is not all 0");
    CHECK(std::any_of(gradients[k].begin(), gradients[k].end(), [](double g) { return g != 0; }));
  }
  {
    INFO(c.name << ": the device against the reference");
    checkErrors(device, c.deviceLimit);
  }
  INFO(c.name << ": the reference's backward against central differences");
  checkErrors(differences, c.differenceLimit);
}

std::vector<double> uniform(size_t n, uint32_t seed, float lo = -1, float hi = 1) {
  return toDouble(randomFloats(n, seed, lo, hi));
}
size_t countOf(const std::vector<int64_t>& shape) {
  size_t n = 1;
  for (int64_t d : shape) n *= size_t(d);
  return n;
}

// ---------------------------------------------------------------- the table: a case per op and shape

// The render of T_o through G's parts and U, V (3 channels), with or without T_o's coverage; U, V
// away from the texel grid (finite differences across a grid line measure nothing). The image
// is measured value by value, the gradients norm-relative: dUV is a difference of the
// footprint's texels and dTexture a sum of pixels' terms of both signs.
OpCase renderCase(int tile, int n, int h, int w, bool withCoverage, uint32_t seed) {
  const AtlasLayout atlas = AtlasLayout::densePose(tile);
  RenderInputs in = randomInputs(atlas, n, h, w, withCoverage, seed);
  in.part[5] = 2.5;  // not a part: the background
  in.part[6] = 25;
  for (auto* v : {&in.uv, &in.part, &in.texture, &in.coverage}) *v = toDouble(std::vector<float>(v->begin(), v->end()));
  const std::vector<int64_t> plane{1, atlas.height(), atlas.width()};
  OpCase c{"render " + std::to_string(n) + "x" + std::to_string(h) + "x" + std::to_string(w) + " tile " +
               std::to_string(tile) + (withCoverage ? " with coverage" : ""),
           {{"uv", {n, 2, h, w}, in.uv, true, 1e-6},
            {"part", {n, 1, h, w}, in.part, false},
            {"texture", {kRenderChannels, atlas.height(), atlas.width()}, in.texture}}};
  if (withCoverage) c.inputs.push_back({"coverage", plane, in.coverage, false});
  c.outputShape = {n, kRenderChannels, h, w};
  c.measure = Measure::Relative;
  c.deviceLimit = 1e-4;
  c.stride = std::max<size_t>(1, in.texture.size() / 2000);
  const auto inputsOf = [=](const Values& v) {
    RenderInputs r{n, h, w, v[0], v[1], v[2], withCoverage ? v[3] : std::vector<double>()};
    return r;
  };
  c.forward = [=](const Values& v) { return renderReference(inputsOf(v), atlas, kBackground); };
  c.backward = [=](const Values& v, const std::vector<double>& dy) {
    const RenderGradients g = renderBackwardReference(inputsOf(v), atlas, dy);
    return Values{g.dUv, {}, g.dTexture, {}};
  };
  c.device = [=](TensorPool& pool, const std::vector<Tensor>& t, const Tensor& dy) {
    Render render(pool, atlas, kBackgroundF);
    Tensor image(pool, {n, kRenderChannels, h, w}), dUv(pool, t[0].shape()), dTexture(pool, t[2].shape());
    const Tensor* coverage = withCoverage ? &t[3] : nullptr;
    render.forward(t[0], t[1], t[2], image, coverage);
    render.backward(t[0], t[1], t[2], dy, dUv, dTexture, GradientMode::Overwrite, coverage);
    return std::pair{toDouble(image.download()),
                     Values{toDouble(dUv.download()), {}, toDouble(dTexture.download()), {}}};
  };
  return c;
}

OpCase activationCase(Activation kind, const char* name) {
  // Values away from ReLU's kink (finite differences across it are meaningless), both signs.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.05f, 4.0f);
  std::vector<double> x(1000);
  for (size_t i = 0; i < x.size(); ++i) x[i] = (i % 2 ? -1.0f : 1.0f) * u(rng);
  OpCase c{std::string("activation ") + name, {{"x", {10, 100}, x}}};
  c.outputShape = {10, 100};
  c.measure = c.gradientMeasure = Measure::Relative;
  c.forward = [kind](const Values& v) {
    std::vector<double> y;
    for (double x : v[0]) y.push_back(activationReference(kind, 0.2, x));
    return y;
  };
  c.backward = [kind](const Values& v, const std::vector<double>& dy) {
    std::vector<double> dx;
    for (size_t i = 0; i < dy.size(); ++i) dx.push_back(dy[i] * activationDerivativeReference(kind, 0.2, v[0][i]));
    return Values{dx};
  };
  c.device = [kind](TensorPool& pool, const std::vector<Tensor>& in, const Tensor& dy) {
    ActivationLayer layer(pool.device(), kind, 0.2);
    Tensor y(pool, in[0].shape()), dx(pool, in[0].shape());
    layer.forward(in[0], y);
    layer.backward(in[0], dy, dx);
    return std::pair{toDouble(y.download()), Values{toDouble(dx.download())}};
  };
  return c;
}

// add and multiply of two tensors (210 values: not a multiple of the group size); scale of one.
OpCase elementwiseCase(const std::string& op) {
  const std::vector<int64_t> shape{2, 3, 5, 7};
  OpCase c{"elementwise " + op, {{"a", shape, uniform(210, 1, -3, 3)}}};
  if (op != "scale") c.inputs.push_back({"b", shape, uniform(210, 2, -3, 3)});
  c.outputShape = shape;
  c.measure = Measure::Relative;
  c.deviceLimit = 1e-6;
  c.forward = [op](const Values& v) {
    return op == "add"        ? addReference(v[0], v[1])
           : op == "multiply" ? multiplyReference(v[0], v[1])
                              : scaleReference(v[0], -1.75);
  };
  c.backward = [op](const Values& v, const std::vector<double>& dy) {  // the rules the layers' callers apply
    if (op == "add") return Values{dy, dy};
    if (op == "multiply") return Values{multiplyReference(dy, v[1]), multiplyReference(dy, v[0])};
    return Values{scaleReference(dy, -1.75)};
  };
  c.device = [op](TensorPool& pool, const std::vector<Tensor>& in, const Tensor&) {
    Elementwise ops(pool.device());
    Tensor y(pool, in[0].shape());
    if (op == "add") ops.add(in[0], in[1], y);
    if (op == "multiply") ops.multiply(in[0], in[1], y);
    if (op == "scale") ops.scale(in[0], -1.75, y);
    return std::pair{toDouble(y.download()), Values(in.size())};  // no device backward
  };
  return c;
}

// The generator's input layout (25 parts, U, V) and one more piece; its backward is the split.
OpCase concatCase() {
  const std::vector<int> pieces{25, 2, 3};
  const int n = 2, h = 5, w = 7, plane = h * w;
  OpCase c{"channels concat", {}};
  for (size_t k = 0; k < pieces.size(); ++k)
    c.inputs.push_back({"piece " + std::to_string(k),
                        {n, pieces[k], h, w},
                        uniform(size_t(n) * pieces[k] * plane, uint32_t(100 + k), -5, 5)});
  c.outputShape = {n, 30, h, w};
  c.measure = c.gradientMeasure = Measure::Relative;
  c.deviceLimit = 0;  // copies
  c.forward = [=](const Values& v) { return concatReference(v, pieces, n, plane); };
  c.backward = [=](const Values&, const std::vector<double>& dy) { return splitReference(dy, pieces, n, plane); };
  c.device = [=](TensorPool& pool, const std::vector<Tensor>& in, const Tensor& dy) {
    Channels channels(pool.device());
    Tensor whole(pool, {n, 30, h, w});
    channels.concat({&in[0], &in[1], &in[2]}, whole);
    std::vector<Tensor> back;
    for (int p : pieces) back.emplace_back(pool, std::vector<int64_t>{n, p, h, w});
    channels.split(dy, {&back[0], &back[1], &back[2]});
    Values d;
    for (Tensor& t : back) d.push_back(toDouble(t.download()));
    return std::pair{toDouble(whole.download()), d};
  };
  return c;
}

// The discriminator's head (batch 32, 128 x 2 x 2 -> 1) and wider ones, flattened and per pixel.
OpCase denseCase(DenseMode mode, std::vector<int64_t> shape, int outputs) {
  const bool flat = mode == DenseMode::Flatten;
  const int64_t n = shape[0], features = flat ? shape[1] * shape[2] * shape[3] : shape[1];
  const int64_t positions = flat ? 1 : shape[2] * shape[3];
  OpCase c{
      std::string("dense ") + (flat ? "flatten " : "per pixel ") + shapeText(shape) + " -> " + std::to_string(outputs),
      {{"x", shape, uniform(countOf(shape), 9, -2, 2)},
       {"W", {outputs, features}, uniform(size_t(outputs * features), 7, -0.2f, 0.2f)},
       {"b", {outputs}, uniform(size_t(outputs), 8)}}};
  c.outputShape = flat ? std::vector<int64_t>{n, outputs, 1, 1} : std::vector<int64_t>{n, outputs, shape[2], shape[3]};
  c.stride = std::max<size_t>(1, countOf(shape) / 300);
  c.forward = [=](const Values& v) { return denseReference(v[0], n, positions, v[1], v[2]); };
  c.backward = [=](const Values& v, const std::vector<double>& dy) {
    const DenseGradients g = denseBackwardReference(v[0], n, positions, v[1], dy);
    return Values{g.dx, g.dWeight, g.dBias};
  };
  c.device = [=](TensorPool& pool, const std::vector<Tensor>& in, const Tensor& dy) {
    Dense dense(pool, int(features), outputs, mode);
    dense.weight.upload(const_cast<Tensor&>(in[1]).download());
    dense.bias.upload(const_cast<Tensor&>(in[2]).download());
    Tensor y(pool, dense.outputShape(in[0])), dx(pool, in[0].shape());
    dense.forward(in[0], y);
    dense.backward(in[0], dy, dx);
    return std::pair{toDouble(y.download()), Values{toDouble(dx.download()), toDouble(dense.dWeight.download()),
                                                    toDouble(dense.dBias.download())}};
  };
  return c;
}

OpCase convCase(const ConvCase& k, ConvAlgorithm algorithm) {
  const Conv2dShape s = k.shape;
  OpCase c{std::string("conv2d ") + convAlgorithmName(algorithm) + " " + k.name,
           {{"x", {k.n, s.inChannels, k.h, k.w}, uniform(size_t(k.n) * s.inChannels * k.h * k.w, 11)},
            {"W", {s.outChannels, int64_t(s.columnRows())}, uniform(size_t(s.outChannels) * s.columnRows(), 12)}}};
  if (s.bias) c.inputs.push_back({"b", {s.outChannels}, uniform(size_t(s.outChannels), 13)});
  c.outputShape = {k.n, s.outChannels, s.outputSize(k.h), s.outputSize(k.w)};
  c.stride = 3;
  const std::vector<double> noBias(s.outChannels, 0.0);
  c.forward = [=](const Values& v) { return conv2dReference(v[0], k.n, k.h, k.w, s, v[1], s.bias ? v[2] : noBias); };
  c.backward = [=](const Values& v, const std::vector<double>& dy) {
    const ConvGradients g = conv2dBackwardReference(v[0], k.n, k.h, k.w, s, v[1], dy);
    return s.bias ? Values{g.dx, g.dWeight, g.dBias} : Values{g.dx, g.dWeight};
  };
  c.device = [=](TensorPool& pool, const std::vector<Tensor>& in, const Tensor& dy) {
    Conv2d conv(pool, s, {algorithm});
    conv.weight.upload(const_cast<Tensor&>(in[1]).download());
    if (s.bias) conv.bias.upload(const_cast<Tensor&>(in[2]).download());
    Tensor y(pool, conv.outputShape(in[0])), dx(pool, in[0].shape());
    conv.forward(in[0], y);
    conv.backward(in[0], dy, &dx);
    Values d{toDouble(dx.download()), toDouble(conv.dWeight.download())};
    if (s.bias) d.push_back(toDouble(conv.dBias.download()));
    return std::pair{toDouble(y.download()), d};
  };
  return c;
}

// Train mode, the batch's own statistics: x with a per-channel offset and spread (statistics far
// from 0 and 1); 576 values per channel (chunks of 256, the last one short), or a discriminator
// block's 128 channels (batch 32, 8 x 8).
OpCase batchNormCase(std::vector<int64_t> shape) {
  constexpr double kEpsilon = 1e-3;  // BatchNormOptions' default, the official's
  std::vector<double> x = uniform(countOf(shape), 21);
  const size_t plane = size_t(shape[2] * shape[3]);
  for (size_t i = 0; i < x.size(); ++i) {
    const size_t ch = i / plane % shape[1];
    x[i] = float(float(x[i]) * (0.5f + ch) + 3.0f * ch - 2.0f);
  }
  OpCase c{"batchnorm train " + shapeText(shape),
           {{"x", shape, x},
            {"gamma", {shape[1]}, uniform(size_t(shape[1]), 22, 0.5f, 2.0f)},
            {"beta", {shape[1]}, uniform(size_t(shape[1]), 23)}}};
  c.outputShape = shape;
  c.deviceLimit = 1e-4;
  c.stride = std::max<size_t>(1, countOf(shape) / 300);
  c.forward = [=](const Values& v) {
    return batchNormReference(v[0], shape, v[1], v[2], batchStatisticsReference(v[0], shape), kEpsilon);
  };
  c.backward = [=](const Values& v, const std::vector<double>& dy) {
    const BatchNormGradients g = batchNormBackwardReference(v[0], shape, v[1], dy, true, {}, kEpsilon);
    return Values{g.dx, g.dGamma, g.dBeta};
  };
  c.device = [=](TensorPool& pool, const std::vector<Tensor>& in, const Tensor& dy) {
    BatchNorm2d bn(pool, int(shape[1]));
    bn.gamma.upload(const_cast<Tensor&>(in[1]).download());
    bn.beta.upload(const_cast<Tensor&>(in[2]).download());
    Tensor y(pool, shape), dx(pool, shape);
    bn.forward(in[0], y);
    bn.backward(in[0], dy, dx);
    return std::pair{toDouble(y.download()),
                     Values{toDouble(dx.download()), toDouble(bn.dGamma.download()), toDouble(bn.dBeta.download())}};
  };
  return c;
}

}  // namespace

// The table, a test case per family (Oclgrind runs the small ones: .ci/sanitizers/oclgrind_tests.txt).
TEST_CASE("ops: activations against their reference, forward and backward", "[nn]") {
  for (const auto& [kind, name] : {std::pair{Activation::ReLU, "relu"},
                                   {Activation::LeakyReLU, "leaky"},
                                   {Activation::Tanh, "tanh"},
                                   {Activation::Sigmoid, "sigmoid"}})
    checkOp(activationCase(kind, name));
}

TEST_CASE("ops: elementwise add, multiply and scale against their reference", "[nn]") {
  for (const char* op : {"add", "multiply", "scale"}) checkOp(elementwiseCase(op));
}

TEST_CASE("ops: channel concat and its backward, the split, against the reference", "[nn]") { checkOp(concatCase()); }

TEST_CASE("ops: dense, flattened and per pixel, against its reference", "[nn]") {
  // The discriminator's head (batch 32, 128 x 2 x 2 -> 1) flattened and per pixel, and wider ones.
  checkOp(denseCase(DenseMode::Flatten, {32, 128, 2, 2}, 1));
  checkOp(denseCase(DenseMode::PerPixel, {32, 128, 2, 2}, 1));
  checkOp(denseCase(DenseMode::Flatten, {5, 6, 3, 3}, 7));
  checkOp(denseCase(DenseMode::PerPixel, {3, 9, 4, 5}, 6));
}

TEST_CASE("ops: batchnorm in train mode against its reference", "[nn]") {
  checkOp(batchNormCase({4, 3, 12, 12}));
  checkOp(batchNormCase({32, 128, 8, 8}));
}

TEST_CASE("ops: the render against its reference, with and without coverage", "[nn]") {
  for (const bool withCoverage : {false, true}) {
    checkOp(renderCase(6, 2, 5, 4, withCoverage, withCoverage ? 11 : 12));
    checkOp(renderCase(16, 3, 20, 24, withCoverage, withCoverage ? 21 : 22));
  }
}

TEST_CASE("ops: conv2d, both device paths, against its reference", "[nn]") {
  for (ConvAlgorithm algorithm : {ConvAlgorithm::Packed, ConvAlgorithm::ClBlast})
    for (const ConvCase& k : kConvCases) checkOp(convCase(k, algorithm));
}

}  // namespace tuv::test
