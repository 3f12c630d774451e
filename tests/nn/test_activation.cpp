// Activations (host/nn/activation.hpp): the device against the C++ reference, and the
// reference's derivative against central finite differences.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "host/core/errors.hpp"
#include "host/nn/activation.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

namespace {
const Activation kAll[] = {Activation::ReLU, Activation::LeakyReLU, Activation::Tanh, Activation::Sigmoid};

// Values away from ReLU's kink (finite differences across it are meaningless), both signs.
std::vector<float> inputs(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.05f, 4.0f);
  std::vector<float> x(n);
  for (size_t i = 0; i < n; ++i) x[i] = (i % 2 ? -1.0f : 1.0f) * u(rng);
  return x;
}
}  // namespace

TEST_CASE("activations: the reference's derivative agrees with central finite differences", "[nn]") {
  for (Activation kind : kAll)
    for (float x : inputs(200, 4)) {
      const double h = 1e-5;
      const double fd = (activationReference(kind, 0.2, x + h) - activationReference(kind, 0.2, x - h)) / (2 * h);
      const double analytic = activationDerivativeReference(kind, 0.2, x);
      INFO("kind " << static_cast<int>(kind) << " x " << x);
      CHECK(std::abs(fd - analytic) <= 1e-3 * std::max(1.0, std::abs(analytic)));
    }
}

TEST_CASE("activations: device forward and backward equal the reference within 1e-5", "[nn]") {
  TensorPool pool(testDevice());
  const std::vector<float> xs = inputs(1000, 5), dys = inputs(1000, 6);
  for (Activation kind : kAll) {
    INFO("kind " << static_cast<int>(kind));
    ActivationLayer layer(pool.device(), kind, 0.2);
    Tensor x(pool, {10, 100}), y(pool, {10, 100}), dy(pool, {10, 100}), dx(pool, {10, 100});
    x.upload(xs);
    dy.upload(dys);
    layer.forward(x, y);
    layer.backward(x, dy, dx);
    const std::vector<float> yv = y.download(), dxv = dx.download();
    double worstY = 0, worstDx = 0;
    for (size_t i = 0; i < xs.size(); ++i) {
      const double ry = activationReference(kind, 0.2, xs[i]);
      const double rdx = dys[i] * activationDerivativeReference(kind, 0.2, xs[i]);
      worstY = std::max(worstY, std::abs(yv[i] - ry) / std::max(1e-3, std::abs(ry)));
      worstDx = std::max(worstDx, std::abs(dxv[i] - rdx) / std::max(1e-3, std::abs(rdx)));
    }
    CHECK(worstY <= 1e-5);
    CHECK(worstDx <= 1e-5);
  }
}

TEST_CASE("activations: tensors of other shapes are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  ActivationLayer layer(pool.device(), Activation::Tanh);
  Tensor x(pool, {4}), y(pool, {5});
  CHECK_THROWS_AS(layer.forward(x, y), Error);
}

}  // namespace tuv::test
