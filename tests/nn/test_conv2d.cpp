// Conv2d (host/nn/conv2d.hpp) beyond the op table (tests/nn/test_ops.cpp, which checks both
// device paths and the reference's backward): chunked images, accumulated gradients, every GEMM
// tile the tuner may pick, the path Auto takes, and refused shapes.
#include <catch2/catch.hpp>

#include <array>

#include "host/core/errors.hpp"
#include "host/nn/conv2d.hpp"
#include "host/nn/gemm.hpp"
#include "host/runtime/tuning.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/conv_cases.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
// Float-representable doubles, so that the device and the reference see the same inputs.
std::vector<double> randomDoubles(size_t n, uint32_t seed) { return toDouble(randomFloats(n, seed)); }
std::vector<float> toFloat(const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); }

// One forward and backward of `c` on the device against the reference; the worst norm-relative
// errors (sums of many signed terms cancel to near zero in places, where a per-value relative
// error measures float rounding, not the kernel) of y, dx, dW and db, after `passes` backward passes (more than one:
// accumulated).
struct DeviceErrors {
  double y = 0, dx = 0, dW = 0, db = 0;
};
DeviceErrors runOnDevice(const ConvCase& c, const ConvOptions& options, int passes = 1) {
  TensorPool pool(testDevice());
  const Conv2dShape& s = c.shape;
  const std::vector<double> x = randomDoubles(size_t(c.n) * s.inChannels * c.h * c.w, 11);
  const std::vector<double> w = randomDoubles(size_t(s.outChannels) * s.columnRows(), 12);
  const std::vector<double> b = randomDoubles(s.outChannels, 13);
  Conv2d conv(pool, s, options);
  conv.weight.upload(toFloat(w));
  conv.bias.upload(toFloat(b));
  Tensor tx(pool, {c.n, s.inChannels, c.h, c.w});
  tx.upload(toFloat(x));
  Tensor ty(pool, conv.outputShape(tx)), tdy(pool, conv.outputShape(tx)), tdx(pool, tx.shape());
  const std::vector<double> dy = randomDoubles(ty.count(), 14);
  tdy.upload(toFloat(dy));
  conv.forward(tx, ty);
  for (int p = 0; p < passes; ++p)
    conv.backward(tx, tdy, &tdx, p == 0 ? GradientMode::Overwrite : GradientMode::Accumulate);
  const std::vector<double> want = conv2dReference(x, c.n, c.h, c.w, s, w, b);
  ConvGradients g = conv2dBackwardReference(x, c.n, c.h, c.w, s, w, dy);
  for (double& v : g.dWeight) v *= passes;
  for (double& v : g.dBias) v *= passes;
  DeviceErrors e{worstNormRelative(ty.download(), want), worstNormRelative(tdx.download(), g.dx),
                 worstNormRelative(conv.dWeight.download(), g.dWeight), 0};
  if (s.bias) e.db = worstNormRelative(conv.dBias.download(), g.dBias);
  return e;
}

void checkDevice(const DeviceErrors& e) {
  INFO("worst norm-relative errors: y " << e.y << ", dx " << e.dx << ", dW " << e.dW << ", db " << e.db);
  CHECK(e.y <= 1e-5);
  CHECK(e.dx <= 1e-5);
  CHECK(e.dW <= 1e-5);
  CHECK(e.db <= 1e-5);
}
}  // namespace

TEST_CASE("conv2d: the packed path gives the same result one image per chunk, and accumulates", "[nn]") {
  for (const ConvCase& c : kConvCases) {
    INFO(c.name);
    ConvOptions oneImage{ConvAlgorithm::Packed, 1};  // a budget of 1 byte: every chunk is one image
    checkDevice(runOnDevice(c, oneImage));
    checkDevice(runOnDevice(c, {ConvAlgorithm::Packed}, 2));
  }
  checkDevice(runOnDevice(kConvCases[1], {ConvAlgorithm::ClBlast}, 2));
}

TEST_CASE("conv2d: Auto takes the packed path on a CPU device", "[nn]") {
  TensorPool pool(testDevice());
  Conv2d conv(pool, {2, 2, 3, 1, 1, true});
  CHECK(conv.algorithm() == (testDevice().info().type == "cpu" ? ConvAlgorithm::Packed : ConvAlgorithm::ClBlast));
}

TEST_CASE("conv2d: bad shapes are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  CHECK_THROWS_AS(Conv2d(pool, {0, 2, 3, 1, 1, true}), Error);
  CHECK_THROWS_AS(Conv2d(pool, {2, 2, 3, 0, 1, true}), Error);
  CHECK_THROWS_AS(Conv2d(pool, {2, 2, 3, 1, -1, true}), Error);
  Conv2d conv(pool, {2, 3, 3, 1, 0, true});
  Tensor wrongChannels(pool, {1, 3, 8, 8}), tooSmall(pool, {1, 2, 2, 2}), x(pool, {1, 2, 8, 8});
  CHECK_THROWS_WITH(conv.outputShape(wrongChannels), Catch::Contains("channels"));
  CHECK_THROWS_WITH(conv.outputShape(tooSmall), Catch::Contains("smaller than the kernel"));
  Tensor wrongY(pool, {1, 3, 8, 8});
  CHECK_THROWS_AS(conv.forward(x, wrongY), Error);
}

}  // namespace tuv::test

namespace tuv::test {

TEST_CASE("conv2d: every GEMM tile the tuner may pick equals the reference, with the same bits as the others", "[nn]") {
  // Issue 40: the tile is per device (host/nn/gemm.hpp); the untuned AVX-512 and AVX2 shapes, and
  // the edges of the search space: vectors of 4, 8 and 16, rows from 2 to 16, 1 to 4 vectors. Each
  // sums every output in the same order, and dW's chunks and slices do not follow the tile: the
  // same errors against the reference (the same values) for every tile, and on every run.
  const std::vector<std::array<long, 4>> tiles = {{8, 3, 16, 16}, {6, 2, 8, 16},  {4, 3, 8, 8}, {2, 1, 4, 1},
                                                  {5, 4, 4, 64},  {16, 1, 16, 2}, {7, 2, 8, 32}};
  std::vector<DeviceErrors> first;  // the first tile's, per case
  for (const auto& [rows, vectors, vector, groups] : tiles) {
    const TuningOverride tile("gemm",
                              {{"TILE_ROWS", rows}, {"TILE_VECTORS", vectors}, {"VECTOR", vector}, {"GROUPS", groups}});
    for (size_t k = 0; k < std::size(kConvCases); ++k) {
      const ConvCase& c = kConvCases[k];
      INFO(rows << " x " << vectors << " vectors of " << vector << ", " << groups << " groups: " << c.name);
      const DeviceErrors once = runOnDevice(c, {ConvAlgorithm::Packed});
      checkDevice(once);
      if (first.size() <= k) {
        first.push_back(once);
        const DeviceErrors again = runOnDevice(c, {ConvAlgorithm::Packed});
        CHECK(once.y == again.y);
        CHECK(once.dW == again.dW);
      }
      CHECK(once.y == first[k].y);
      CHECK(once.dx == first[k].dx);
      CHECK(once.dW == first[k].dW);
      CHECK(once.db == first[k].db);
    }
  }
}

TEST_CASE("gemm: an untuned device gets the tile its vector registers hold", "[nn]") {
  auto tileOf = [](const std::string& name, const std::string& type = "cpu", unsigned width = 16) {
    DeviceInfo d;
    d.platform = "Portable Computing Language";
    d.name = name;
    d.type = type;
    d.floatVector = width;
    TunedValues v;
    for (const TuningParameter& p : gemmTuning(d).parameters) v[p.name] = p.defaultValue;
    return std::array<long, 3>{v.at("TILE_ROWS"), v.at("TILE_VECTORS"), v.at("VECTOR")};
  };
  using T = std::array<long, 3>;
  CHECK(tileOf("pthread-skylake-avx512-Intel(R) Xeon(R)") == T{8, 3, 16});
  CHECK(tileOf("pthread-znver4-AMD EPYC 9654") == T{8, 3, 16});
  CHECK(tileOf("pthread-haswell-AMD EPYC") == T{6, 2, 8});  // PoCL says 16 floats wide: two ymm registers
  CHECK(tileOf("pthread-znver3-AMD EPYC 7763") == T{6, 2, 8});
  CHECK(tileOf("pthread-x86-64-generic", "cpu", 4) == T{6, 2, 4});
  CHECK(tileOf("NVIDIA H100", "gpu") == T{8, 3, 16});  // GPUs run clBLAST; the packed path keeps its shape
}

}  // namespace tuv::test
