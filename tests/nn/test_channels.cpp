// Channel concatenation and split (host/nn/channels.hpp) beyond the op table
// (tests/nn/test_ops.cpp: concat and its backward, the split, bit for bit), and the one-hot part
// index (host/nn/onehot.hpp): the device against the C++ reference, and refused shapes.
#include <catch2/catch.hpp>

#include <cmath>

#include "host/core/errors.hpp"
#include "host/nn/channels.hpp"
#include "host/nn/onehot.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
constexpr int kN = 2, kH = 5, kW = 7, kPlane = kH * kW;
}  // namespace

TEST_CASE("channels: pieces that do not make up the whole are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  Channels channels(pool.device());
  Tensor a(pool, {2, 3, 4, 4}), b(pool, {2, 1, 4, 4}), tall(pool, {2, 1, 5, 4}), whole(pool, {2, 4, 4, 4});
  Tensor flat(pool, {2, 64});
  CHECK_THROWS_WITH(channels.concat({&a, &a}, whole), Catch::Contains("6 channels"));
  CHECK_THROWS_WITH(channels.concat({&a, &tall}, whole), Catch::Contains("N, H and W"));
  CHECK_THROWS_WITH(channels.split(whole, {&a, &flat}), Catch::Contains("not N x C x H x W"));
  CHECK_THROWS_AS(channels.split(whole, {}), Error);
  CHECK_NOTHROW(channels.split(whole, {&a, &b}));
}

TEST_CASE("onehot: part indices 0..24 on the device give the reference, and other values an all-zero pixel", "[nn]") {
  TensorPool pool(testDevice());
  OneHot oneHot(pool.device());
  std::vector<float> index(kN * kPlane);
  for (size_t i = 0; i < index.size(); ++i) index[i] = static_cast<float>(i % 25);
  const std::vector<float> odd{-1.0f, 25.0f, 2.5f, NAN, 1e9f, -0.0f};  // -0 is 0
  std::copy(odd.begin(), odd.end(), index.begin() + 3);
  Tensor x = Tensor::fromHost(pool, {{kN, 1, kH, kW}, index}), y(pool, {kN, 25, kH, kW});
  oneHot.forward(x, y);
  const std::vector<double> expected = oneHotReference(index, kN, kPlane, 25);
  CHECK(toDouble(y.download()) == expected);
  for (int i = 0; i < kPlane; ++i) {  // each pixel of image 0: one 1, or none for the odd values but -0
    double ones = 0;
    for (int k = 0; k < 25; ++k) ones += expected[size_t(k) * kPlane + i];
    INFO("pixel " << i << " index " << index[i]);
    CHECK(ones == (i >= 3 && i < 8 ? 0 : 1));
  }
  CHECK(expected[size_t(index[2]) * kPlane + 2] == 1);
}

TEST_CASE("onehot: an index of several channels or an output of other classes is refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  OneHot oneHot(pool.device());
  Tensor two(pool, {1, 2, 3, 3}), one(pool, {1, 1, 3, 3}), y(pool, {1, 25, 3, 3}), y24(pool, {1, 24, 3, 3});
  CHECK_THROWS_WITH(oneHot.forward(two, y), Catch::Contains("N x 1 x H x W"));
  CHECK_THROWS_WITH(oneHot.forward(one, y24), Catch::Contains("[1, 25, 3, 3]"));
  CHECK_THROWS_AS(OneHot(pool.device(), 0), Error);
}

}  // namespace tuv::test
