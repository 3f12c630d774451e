// Batch normalisation (host/nn/batchnorm.hpp) beyond the op table (tests/nn/test_ops.cpp: train
// mode on the device and its reference's backward): the reference's backward in eval mode, the
// running averages, eval against train mode, the same bits every run, and refused shapes. The device
// is measured norm-relative (worstNormRelative: the largest error over the largest value), the
// finite differences value by value (worstRelative, floor 1e-3).
#include <catch2/catch.hpp>

#include <cstring>

#include "host/core/errors.hpp"
#include "host/nn/batchnorm.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
constexpr double kEpsilon = 1e-3;  // BatchNormOptions' default, the official's

// Inputs of one case: x with a per-channel offset and spread (statistics far from 0 and 1),
// gamma, beta and dy.
struct BnCase {
  std::vector<int64_t> shape;
  std::vector<float> x, gamma, beta, dy;
  BnCase(std::vector<int64_t> s, uint32_t seed) : shape(std::move(s)) {
    const size_t n = shape[0] * shape[1] * shape[2] * shape[3], plane = shape[2] * shape[3];
    x = randomFloats(n, seed, -1, 1);
    for (size_t i = 0; i < n; ++i) {
      const size_t c = i / plane % shape[1];
      x[i] = x[i] * (0.5f + c) + 3.0f * c - 2.0f;
    }
    gamma = randomFloats(shape[1], seed + 1, 0.5f, 2.0f);
    beta = randomFloats(shape[1], seed + 2, -1, 1);
    dy = randomFloats(n, seed + 3, -1, 1);
  }
  int64_t count() const { return shape[0] * shape[2] * shape[3]; }
};

BatchNormStatistics initialRunning(int64_t channels) {
  return {std::vector<double>(channels, 0.0), std::vector<double>(channels, 1.0)};
}

// The layer's gamma and beta set from the case.
void load(BatchNorm2d& bn, const BnCase& k) {
  bn.gamma.upload(k.gamma);
  bn.beta.upload(k.beta);
}
}  // namespace

TEST_CASE("batchnorm: in eval mode the reference's backward agrees with central finite differences", "[nn]") {
  // Train mode: the op table (tests/nn/test_ops.cpp).
  const BnCase k({2, 3, 4, 5}, 11);
  const std::vector<double> x = toDouble(k.x), gamma = toDouble(k.gamma), beta = toDouble(k.beta);
  const std::vector<double> w = toDouble(k.dy);  // L = w . y, so dy = w
  const BatchNormStatistics running{{0.3, -1.0, 4.0}, {0.5, 2.0, 9.0}};
  const auto loss = [&](const std::vector<double>& xs, const std::vector<double>& g, const std::vector<double>& b) {
    return dot(w, batchNormReference(xs, k.shape, g, b, running, kEpsilon));
  };
  const BatchNormGradients g = batchNormBackwardReference(x, k.shape, gamma, w, false, running, kEpsilon);
  const auto byX = [&](const std::vector<double>& v) { return loss(v, gamma, beta); };
  const auto byGamma = [&](const std::vector<double>& v) { return loss(x, v, beta); };
  const auto byBeta = [&](const std::vector<double>& v) { return loss(x, gamma, v); };
  checkErrors({{"dx", worstRelative(numericGradient(byX, x), g.dx)},
               {"dgamma", worstRelative(numericGradient(byGamma, gamma), g.dGamma)},
               {"dbeta", worstRelative(numericGradient(byBeta, beta), g.dBeta)}},
              1e-3);
}

TEST_CASE("batchnorm: train mode's running averages on the device equal the reference", "[nn]") {
  TensorPool pool(testDevice());
  // 576 values per channel: chunks of 256, the last one short; then a discriminator block's
  // 128 channels (batch 32, 8 x 8), 2048 values per channel, offsets up to 379.
  for (const std::vector<int64_t>& shape : {std::vector<int64_t>{4, 3, 12, 12}, std::vector<int64_t>{32, 128, 8, 8}}) {
    const BnCase k(shape, 21);
    const int channels = static_cast<int>(shape[1]);
    BatchNorm2d bn(pool, channels);
    load(bn, k);
    Tensor y(pool, k.shape);
    bn.forward(Tensor::fromHost(pool, {k.shape, k.x}), y);
    BatchNormStatistics running = initialRunning(channels);
    runningUpdateReference(running, batchStatisticsReference(toDouble(k.x), k.shape), k.count(), 0.9);
    INFO(shapeText(shape) << ", worst norm-relative");
    checkErrors({{"running mean", worstNormRelative(bn.runningMean.download(), running.mean)},
                 {"running var", worstNormRelative(bn.runningVar.download(), running.var)}},
                1e-4);
  }
}

TEST_CASE("batchnorm: eval mode normalises with the running averages of two train steps, forward and backward",
          "[nn]") {
  TensorPool pool(testDevice());
  const BnCase first({3, 4, 6, 5}, 31), second({3, 4, 6, 5}, 41), probe({3, 4, 6, 5}, 51);
  BatchNormOptions options;
  options.decay = 0.7;  // far from 1, so two steps move the averages well away from their start
  BatchNorm2d bn(pool, 4, options);
  load(bn, probe);
  Tensor y(pool, probe.shape), dx(pool, probe.shape);
  BatchNormStatistics running = initialRunning(4);
  for (const BnCase* k : {&first, &second}) {
    bn.forward(Tensor::fromHost(pool, {k->shape, k->x}), y);
    runningUpdateReference(running, batchStatisticsReference(toDouble(k->x), k->shape), k->count(), 0.7);
  }
  const NamedErrors averages{{"running mean", worstNormRelative(bn.runningMean.download(), running.mean)},
                             {"running var", worstNormRelative(bn.runningVar.download(), running.var)}};

  Tensor x = Tensor::fromHost(pool, {probe.shape, probe.x}), dy = Tensor::fromHost(pool, {probe.shape, probe.dy});
  const std::vector<double> xs = toDouble(probe.x), gamma = toDouble(probe.gamma), beta = toDouble(probe.beta);
  bn.forward(x, y);
  const std::vector<float> trainY = y.download();
  bn.training = false;
  const std::vector<float> meanBefore = bn.runningMean.download();
  bn.forward(x, y);
  bn.backward(x, dy, dx);
  const std::vector<float> evalY = y.download();
  CHECK(bn.runningMean.download() == meanBefore);  // eval mode leaves the averages alone

  running = {toDouble(bn.runningMean.download()), toDouble(bn.runningVar.download())};
  const BatchNormGradients g =
      batchNormBackwardReference(xs, probe.shape, gamma, toDouble(probe.dy), false, running, kEpsilon);
  INFO("worst norm-relative, eval mode");
  checkErrors(averages, 1e-4);
  checkErrors({{"y", worstNormRelative(evalY, batchNormReference(xs, probe.shape, gamma, beta, running, kEpsilon))},
               {"dx", worstNormRelative(dx.download(), g.dx)},
               {"dgamma", worstNormRelative(bn.dGamma.download(), g.dGamma)},
               {"dbeta", worstNormRelative(bn.dBeta.download(), g.dBeta)}},
              1e-4);
  // Train mode on the same x gives another output: its own statistics, not the running ones.
  const double trainVsEval = worstNormRelative(trainY, toDouble(evalY));
  INFO("train against eval " << trainVsEval);
  CHECK(trainVsEval > 0.1);
}

TEST_CASE("batchnorm: gradients accumulate over two batches, and a forward and backward give the same bits", "[nn]") {
  TensorPool pool(testDevice());
  const BnCase a({2, 3, 16, 10}, 61), b({2, 3, 16, 10}, 71);  // 320 per channel: two chunks
  const auto run = [&](std::vector<float>& y, std::vector<float>& dx, std::vector<float>& dGamma) {
    BatchNorm2d bn(pool, 3);
    load(bn, a);
    Tensor out(pool, a.shape), grad(pool, a.shape);
    for (const BnCase* k : {&a, &b}) {
      const Tensor x = Tensor::fromHost(pool, {k->shape, k->x}), dy = Tensor::fromHost(pool, {k->shape, k->dy});
      bn.forward(x, out);
      bn.backward(x, dy, grad, k == &a ? GradientMode::Overwrite : GradientMode::Accumulate);
    }
    y = out.download();
    dx = grad.download();
    dGamma = bn.dGamma.download();
    return bn.dBeta.download();
  };
  std::vector<float> y1, dx1, dGamma1, y2, dx2, dGamma2;
  const std::vector<float> dBeta1 = run(y1, dx1, dGamma1), dBeta2 = run(y2, dx2, dGamma2);
  CHECK(std::memcmp(y1.data(), y2.data(), y1.size() * 4) == 0);
  CHECK(std::memcmp(dx1.data(), dx2.data(), dx1.size() * 4) == 0);
  CHECK(dGamma1 == dGamma2);
  CHECK(dBeta1 == dBeta2);

  const BatchNormStatistics unused = initialRunning(3);
  std::vector<double> dGamma(3, 0.0), dBeta(3, 0.0);
  for (const BnCase* k : {&a, &b}) {
    const BatchNormGradients g = batchNormBackwardReference(toDouble(k->x), k->shape, toDouble(a.gamma),
                                                            toDouble(k->dy), true, unused, kEpsilon);
    for (int c = 0; c < 3; ++c) {
      dGamma[c] += g.dGamma[c];
      dBeta[c] += g.dBeta[c];
    }
  }
  const double worstGamma = worstNormRelative(dGamma1, dGamma), worstBeta = worstNormRelative(dBeta1, dBeta);
  INFO("worst norm-relative of the summed gradients: dgamma " << worstGamma << ", dbeta " << worstBeta);
  CHECK(worstGamma <= 1e-4);
  CHECK(worstBeta <= 1e-4);
}

TEST_CASE("batchnorm: a fixed gamma (the official scale=False) is left out of the parameters", "[nn]") {
  TensorPool pool(testDevice());
  BatchNormOptions options;
  options.learnScale = false;
  BatchNorm2d fixed(pool, 5, options), learned(pool, 5);
  REQUIRE(fixed.parameters().size() == 1);
  CHECK(fixed.parameters()[0] == &fixed.beta);
  CHECK(fixed.gradients()[0] == &fixed.dBeta);
  CHECK(learned.parameters() == std::vector<Tensor*>{&learned.gamma, &learned.beta});
  CHECK(learned.gradients() == std::vector<Tensor*>{&learned.dGamma, &learned.dBeta});
  CHECK(fixed.gamma.download() == std::vector<float>(5, 1.0f));
  CHECK(fixed.runningVar.download() == std::vector<float>(5, 1.0f));
}

TEST_CASE("batchnorm: inputs of other shapes and bad settings are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  BatchNorm2d bn(pool, 3);
  Tensor x(pool, {2, 3, 4, 4}), y(pool, {2, 3, 4, 4}), flat(pool, {2, 48}), other(pool, {2, 4, 4, 4});
  Tensor empty(pool, {0, 3, 4, 4});
  CHECK_THROWS_WITH(bn.forward(flat, flat), Catch::Contains("not N x C x H x W"));
  CHECK_THROWS_WITH(bn.forward(other, other), Catch::Contains("3 channels"));
  CHECK_THROWS_WITH(bn.forward(x, other), Catch::Contains("output"));
  CHECK_THROWS_WITH(bn.backward(x, other, y), Catch::Contains("output gradient"));
  CHECK_THROWS_WITH(bn.backward(x, y, other), Catch::Contains("input gradient"));
  CHECK_THROWS_WITH(bn.forward(empty, empty), Catch::Contains("empty batch"));
  CHECK_THROWS_AS(BatchNorm2d(pool, 0), Error);
  BatchNormOptions bad;
  bad.decay = 1.5;
  CHECK_THROWS_AS(BatchNorm2d(pool, 3, bad), Error);
}

}  // namespace tuv::test
