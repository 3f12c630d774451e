// Element-wise arithmetic (host/nn/elementwise.hpp) beyond the op table (tests/nn/test_ops.cpp:
// add, multiply and scale, and their backward rules): accumulate, an output that is an input,
// zeroBelow, refused shapes.
#include <catch2/catch.hpp>

#include "host/core/errors.hpp"
#include "host/nn/elementwise.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

TEST_CASE("elementwise: accumulate, and add into one of its inputs, on the device equal the reference within 1e-6",
          "[nn]") {
  TensorPool pool(testDevice());
  Elementwise ops(pool.device());
  const std::vector<int64_t> shape{2, 3, 5, 7};  // 210 values: not a multiple of the group size
  const std::vector<float> av = randomFloats(210, 1, -3, 3), bv = randomFloats(210, 2, -3, 3);
  Tensor a(pool, shape), b(pool, shape), y(pool, shape);
  a.upload(av);
  b.upload(bv);
  ops.add(a, b, y);
  // Each step against the reference applied to the device's own inputs: one float rounding each.
  const std::vector<float> yv = y.download();
  std::vector<double> acc = toDouble(yv);  // y += -0.5 b
  accumulateReference(acc, toDouble(bv), -0.5);
  ops.accumulate(y, b, -0.5);
  const std::vector<float> accumulated = y.download();
  ops.add(a, y, a);  // the output may be an input
  checkErrors({{"accumulate", worstRelative(accumulated, acc)},
               {"add in place", worstRelative(a.download(), addReference(toDouble(av), toDouble(accumulated)))}},
              1e-6);
}

TEST_CASE("elementwise: tensors of other shapes are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  Elementwise ops(pool.device());
  Tensor a(pool, {2, 3}), b(pool, {3, 2}), c(pool, {2, 3});
  CHECK_THROWS_AS(ops.add(a, b, c), Error);
  CHECK_THROWS_AS(ops.add(a, c, b), Error);
  CHECK_THROWS_AS(ops.accumulate(a, b), Error);
  CHECK_THROWS_WITH(ops.multiply(a, b, c), Catch::Contains("second factor"));
  CHECK_THROWS_WITH(ops.scale(a, 2, b), Catch::Contains("[3, 2]") && Catch::Contains("[2, 3]"));
}

TEST_CASE("elementwise: zeroBelow clears exactly the values under the threshold, as the reference", "[nn]") {
  TensorPool pool(testDevice());
  Elementwise ops(pool.device());
  std::vector<float> v = randomFloats(300, 3, -200, 200);
  v[0] = 100;  // at the threshold: kept (the official tf.less)
  v[1] = -100;
  v[2] = 99.99f;
  Tensor x(pool, {3, 100});
  x.upload(v);
  ops.zeroBelow(x, 100);
  std::vector<double> expected = toDouble(v);
  zeroBelowReference(expected, 100);
  const std::vector<float> got = x.download();
  size_t zeros = 0, differ = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    zeros += got[i] == 0;
    differ += got[i] != static_cast<float>(expected[i]);
  }
  INFO(zeros << " of 300 cleared");
  CHECK(differ == 0);
  CHECK(zeros > 100);  // about half of a uniform -200..200
  CHECK(zeros < 200);
  CHECK(got[0] == 100);
  CHECK(got[2] == 0);
}

}  // namespace tuv::test
