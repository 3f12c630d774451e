// Activations (host/nn/activation.hpp) beyond the op table (tests/nn/test_ops.cpp, which
// checks every kind on the device and its reference's derivative): refused shapes.
#include <catch2/catch.hpp>

#include "host/core/errors.hpp"
#include "host/nn/activation.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

TEST_CASE("activations: tensors of other shapes are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  ActivationLayer layer(pool.device(), Activation::Tanh);
  Tensor x(pool, {4}), y(pool, {5});
  CHECK_THROWS_AS(layer.forward(x, y), Error);
}

}  // namespace tuv::test
