// Device tensors and their pool (host/nn/tensor.hpp).
#include <catch2/catch.hpp>

#include <cstring>
#include <random>

#include "host/core/errors.hpp"
#include "host/nn/tensor.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

TEST_CASE("tensor: upload and download give the same bits on every device, and NCHW strides", "[nn]") {
  std::mt19937 rng(3);
  std::normal_distribution<float> n(0, 1);
  for (size_t d = 0; d < testDeviceCount(); ++d) {
    TensorPool pool(testDevice(static_cast<int>(d)));
    Tensor t(pool, {2, 3, 4, 5});
    CHECK(t.count() == 120);
    CHECK(t.strides() == std::vector<int64_t>{60, 20, 5, 1});
    std::vector<float> v(t.count());
    for (float& x : v) x = n(rng);
    v[7] = -0.0f;
    t.upload(v);
    const std::vector<float> back = t.download();
    CHECK(std::memcmp(back.data(), v.data(), v.size() * sizeof(float)) == 0);
    const HostTensor h = t.toHost();
    CHECK(h.shape == t.shape());
    Tensor u = Tensor::fromHost(pool, h);
    CHECK(u.download() == back);
    CHECK_THROWS_AS(t.upload(std::vector<float>(3)), Error);
  }
}

TEST_CASE("tensor pool: released buffers are handed out again, nothing leaks", "[nn]") {
  TensorPool pool(testDevice());
  {
    Tensor a(pool, {32, 128, 32, 32});
    Tensor b(pool, {128});
    CHECK(pool.bytesInUse() == (32u * 128 * 32 * 32 + 128) * sizeof(float));
  }
  CHECK(pool.bytesInUse() == 0);
  const size_t cached = pool.bytesCached();
  CHECK(cached == (32u * 128 * 32 * 32 + 128) * sizeof(float));
  for (int step = 0; step < 3; ++step) {  // a training step allocates the same sizes every time
    Tensor a(pool, {32, 128, 32, 32});
    Tensor b(pool, {128});
    CHECK(pool.bytesCached() == 0);
  }
  CHECK(pool.bytesCached() == cached);  // reused, not allocated again
  Tensor moved = Tensor(pool, {4});
  Tensor other = std::move(moved);
  CHECK(pool.bytesInUse() == 16);
  Tensor empty(pool, {0, 3});
  CHECK(empty.count() == 0);
  CHECK(empty.download().empty());
}

TEST_CASE("tensor: a shape that cannot fit is refused with one line", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  CHECK_THROWS_WITH(Tensor(pool, {1 << 20, 1 << 20, 1 << 20, 1 << 20}), Catch::Contains("more values than memory can"));
  CHECK_THROWS_WITH(Tensor(pool, {int64_t(1) << 40}), Catch::Contains("allocates at once"));
  CHECK_THROWS_WITH(Tensor(pool, {2, -1}), Catch::Contains("negative"));
  CHECK(pool.bytesInUse() == 0);
}

}  // namespace tuv::test
