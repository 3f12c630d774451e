// The fully connected layer (host/nn/dense.hpp), flattened and per pixel, beyond the op table
// (tests/nn/test_ops.cpp: the device against the reference, the reference's backward against
// central differences): the output's shape, accumulated gradients, initialisation, refusals.
#include <catch2/catch.hpp>

#include <cmath>

#include "host/core/errors.hpp"
#include "host/nn/dense.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

TEST_CASE("dense: the output's shape in both modes, and Accumulate adds a second backward's gradients", "[nn]") {
  TensorPool pool(testDevice());
  for (const DenseMode mode : {DenseMode::Flatten, DenseMode::PerPixel}) {
    const bool flat = mode == DenseMode::Flatten;
    const std::vector<int64_t> shape{3, 9, 4, 5};
    Dense dense(pool, flat ? 9 * 4 * 5 : 9, 6, mode);
    dense.initialise(7);
    Tensor x = Tensor::fromHost(pool, {shape, randomFloats(3 * 9 * 4 * 5, 9, -2, 2)}), dx(pool, shape);
    const std::vector<int64_t> outShape = dense.outputShape(x);
    CHECK(outShape == (flat ? std::vector<int64_t>{3, 6, 1, 1} : std::vector<int64_t>{3, 6, 4, 5}));
    Tensor y(pool, outShape), dy = Tensor::fromHost(pool, {outShape, randomFloats(y.count(), 10)});
    dense.forward(x, y);
    dense.backward(x, dy, dx);
    std::vector<double> twice = toDouble(dense.dWeight.download());
    for (double& v : twice) v *= 2;
    dense.backward(x, dy, dx, GradientMode::Accumulate);
    INFO((flat ? "flatten" : "per pixel"));
    CHECK(worstNormRelative(dense.dWeight.download(), twice) <= 1e-6);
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
