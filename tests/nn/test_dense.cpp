// The fully connected layer (host/nn/dense.hpp), flattened and per pixel: the reference's
// backward against central finite differences, the device against the reference, refusals.
// The device is measured norm-relative (worstNormRelative: the largest error over the largest
// value; dot products of 512 terms cancel near 0), the finite differences value by value.
#include <catch2/catch.hpp>

#include <cmath>

#include "host/core/errors.hpp"
#include "host/nn/dense.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
struct DenseCase {
  DenseMode mode;
  std::vector<int64_t> shape;  // x, N x C x H x W
  int outputs;
  int64_t features() const { return mode == DenseMode::Flatten ? shape[1] * shape[2] * shape[3] : shape[1]; }
  int64_t positions() const { return mode == DenseMode::Flatten ? 1 : shape[2] * shape[3]; }
  int64_t inputs() const { return shape[0] * shape[1] * shape[2] * shape[3]; }
  const char* name() const { return mode == DenseMode::Flatten ? "flatten" : "per pixel"; }
};
}  // namespace

TEST_CASE("dense: the reference's backward agrees with central finite differences", "[nn]") {
  for (const DenseCase k :
       {DenseCase{DenseMode::Flatten, {3, 2, 2, 3}, 4}, DenseCase{DenseMode::PerPixel, {2, 3, 2, 3}, 2}}) {
    const int64_t n = k.shape[0], p = k.positions();
    const std::vector<double> x = toDouble(randomFloats(k.inputs(), 1));
    const std::vector<double> w = toDouble(randomFloats(k.outputs * k.features(), 2));
    const std::vector<double> b = toDouble(randomFloats(k.outputs, 3));
    const std::vector<double> dy = toDouble(randomFloats(n * k.outputs * p, 4));  // L = dy . y
    const DenseGradients g = denseBackwardReference(x, n, p, w, dy);
    const auto byX = [&](const std::vector<double>& v) { return dot(dy, denseReference(v, n, p, w, b)); };
    const auto byW = [&](const std::vector<double>& v) { return dot(dy, denseReference(x, n, p, v, b)); };
    const auto byB = [&](const std::vector<double>& v) { return dot(dy, denseReference(x, n, p, w, v)); };
    const double worstX = worstRelative(numericGradient(byX, x), g.dx);
    const double worstW = worstRelative(numericGradient(byW, w), g.dWeight);
    const double worstB = worstRelative(numericGradient(byB, b), g.dBias);
    INFO(k.name() << ", worst relative: dx " << worstX << ", dW " << worstW << ", db " << worstB);
    CHECK(worstX <= 1e-3);
    CHECK(worstW <= 1e-3);
    CHECK(worstB <= 1e-3);
  }
}

TEST_CASE("dense: device forward and backward equal the reference within 1e-5 of their scale", "[nn]") {
  TensorPool pool(testDevice());
  // The discriminator's head (batch 32, 128 x 2 x 2 -> 1) flattened and per pixel, and a wider one.
  for (const DenseCase k :
       {DenseCase{DenseMode::Flatten, {32, 128, 2, 2}, 1}, DenseCase{DenseMode::PerPixel, {32, 128, 2, 2}, 1},
        DenseCase{DenseMode::Flatten, {5, 6, 3, 3}, 7}, DenseCase{DenseMode::PerPixel, {3, 9, 4, 5}, 6}}) {
    Dense dense(pool, static_cast<int>(k.features()), k.outputs, k.mode);
    dense.initialise(7);
    const std::vector<float> bv = randomFloats(k.outputs, 8);  // a bias that is not 0
    dense.bias.upload(bv);
    const std::vector<float> xv = randomFloats(k.inputs(), 9, -2, 2);
    Tensor x = Tensor::fromHost(pool, {k.shape, xv}), dx(pool, k.shape);
    const std::vector<int64_t> outShape = dense.outputShape(x);
    Tensor y(pool, outShape);
    const std::vector<float> dyv = randomFloats(y.count(), 10);
    Tensor dy = Tensor::fromHost(pool, {outShape, dyv});
    dense.forward(x, y);
    dense.backward(x, dy, dx);

    const int64_t n = k.shape[0], p = k.positions();
    const std::vector<double> w = toDouble(dense.weight.download());
    const DenseGradients g = denseBackwardReference(toDouble(xv), n, p, w, toDouble(dyv));
    const double worstY = worstNormRelative(y.download(), denseReference(toDouble(xv), n, p, w, toDouble(bv)));
    const double worstX = worstNormRelative(dx.download(), g.dx);
    const double worstW = worstNormRelative(dense.dWeight.download(), g.dWeight);
    const double worstB = worstNormRelative(dense.dBias.download(), g.dBias);
    // Accumulate adds a second backward's gradients to the first's.
    dense.backward(x, dy, dx, GradientMode::Accumulate);
    std::vector<double> twice = g.dWeight;
    for (double& v : twice) v *= 2;
    INFO(k.name() << " " << shapeText(k.shape) << " -> " << k.outputs << ", worst norm-relative");
    CHECK(outShape == (k.mode == DenseMode::Flatten ? std::vector<int64_t>{n, k.outputs, 1, 1}
                                                    : std::vector<int64_t>{n, k.outputs, k.shape[2], k.shape[3]}));
    checkErrors({{"y", worstY},
                 {"dx", worstX},
                 {"dW", worstW},
                 {"db", worstB},
                 {"dW accumulated", worstNormRelative(dense.dWeight.download(), twice)}},
                1e-5);
  }
}

TEST_CASE("dense: initialisation is Xavier uniform with a zero bias, the parameters in a fixed order", "[nn]") {
  TensorPool pool(testDevice());
  Dense dense(pool, 512, 1);
  dense.initialise(3);
  const std::vector<float> w = dense.weight.download();
  const double bound = std::sqrt(6.0 / 513);
  double largest = 0;
  for (float v : w) largest = std::max(largest, std::abs(double(v)));
  CHECK(largest <= bound);
  CHECK(largest > 0.9 * bound);  // 512 draws of U(-a, a) come near a
  CHECK(dense.bias.download() == std::vector<float>{0.0f});
  CHECK(dense.parameters() == std::vector<Tensor*>{&dense.weight, &dense.bias});
  CHECK(dense.gradients() == std::vector<Tensor*>{&dense.dWeight, &dense.dBias});
}

TEST_CASE("dense: inputs that do not fit the layer are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  Dense flat(pool, 12, 2), pixel(pool, 3, 2, DenseMode::PerPixel);
  Tensor x(pool, {4, 3, 2, 2}), wrong(pool, {4, 3, 2, 3}), y(pool, {4, 2, 1, 1}), yPixel(pool, {4, 2, 2, 2});
  Tensor twoD(pool, {4, 12});
  CHECK_THROWS_WITH(flat.forward(wrong, y), Catch::Contains("18 features") && Catch::Contains("takes 12"));
  CHECK_THROWS_WITH(flat.forward(twoD, y), Catch::Contains("not N x C x H x W"));
  CHECK_THROWS_WITH(flat.forward(x, yPixel), Catch::Contains("output"));
  CHECK_THROWS_WITH(pixel.forward(x, y), Catch::Contains("[4, 2, 2, 2]"));
  CHECK_THROWS_WITH(flat.backward(x, yPixel, x), Catch::Contains("output gradient"));
  CHECK_THROWS_WITH(flat.backward(x, y, wrong), Catch::Contains("input gradient"));
  CHECK_THROWS_AS(Dense(pool, 0, 1), Error);
}

}  // namespace tuv::test
