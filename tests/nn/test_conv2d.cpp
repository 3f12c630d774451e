// Conv2d (host/nn/conv2d.hpp): the reference's backward against central finite differences, and
// both device paths (packed GEMM, clBLAST) against the reference, forward and backward, over
// kernel sizes, strides, padding, no bias, chunked images and accumulated gradients.
#include <catch2/catch.hpp>

#include <array>

#include "host/core/errors.hpp"
#include "host/nn/conv2d.hpp"
#include "host/nn/gemm.hpp"
#include "host/runtime/tuning.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
// Float-representable doubles, so that the device and the reference see the same inputs.
std::vector<double> randomDoubles(size_t n, uint32_t seed) { return toDouble(randomFloats(n, seed)); }
std::vector<float> toFloat(const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); }

struct Case {
  const char* name;
  Conv2dShape shape;
  int n, h, w;
};
const Case kCases[] = {
    {"3x3 same", {3, 5, 3, 1, 1, true}, 2, 7, 6},
    {"4x4 stride 2 (the discriminators')", {4, 6, 4, 2, 1, true}, 3, 8, 8},
    {"7x7 same (the generator's)", {2, 9, 7, 1, 3, true}, 2, 9, 10},
    {"1x1 without bias", {5, 3, 1, 1, 0, false}, 2, 4, 5},
    {"5x5 stride 3, no padding", {2, 4, 5, 3, 0, true}, 1, 11, 12},
    // Output rows of 33: whole vectors of 16 pixels and a scalar tail (the column kernels' fast path).
    {"3x3 same, rows wider than a vector", {3, 4, 3, 1, 1, true}, 2, 5, 33},
    // Output rows of whole vectors: the implicit GEMM (the forward; for 3x3 same dx too).
    {"5x5 padding 1, output rows of 16", {2, 3, 5, 1, 1, true}, 1, 6, 18},
    {"3x3 same, rows of 32", {3, 5, 3, 1, 1, true}, 2, 4, 32},
    // 3200 pixels: dW's depth in three slices (kMinSliceDepth 1024).
    {"3x3 same, dW in depth slices", {2, 3, 3, 1, 1, true}, 2, 40, 40},
};
}  // namespace

TEST_CASE("conv2d: the reference's backward agrees with central finite differences", "[nn]") {
  for (const Case& c : kCases) {
    INFO(c.name);
    const Conv2dShape& s = c.shape;
    std::vector<double> x = randomDoubles(size_t(c.n) * s.inChannels * c.h * c.w, 1);
    std::vector<double> w = randomDoubles(size_t(s.outChannels) * s.columnRows(), 2);
    std::vector<double> b = randomDoubles(s.outChannels, 3);
    const size_t outCount = size_t(c.n) * s.outChannels * s.outputSize(c.h) * s.outputSize(c.w);
    const std::vector<double> r = randomDoubles(outCount, 4);  // L = sum(y * r), so dy = r
    const ConvGradients g = conv2dBackwardReference(x, c.n, c.h, c.w, s, w, r);
    // Every third value of x, W and b moved by +-h; L is linear in each, so h can be small.
    auto check = [&](std::vector<double>& param, const std::vector<double>& analytic, const char* what) {
      const double h = 1e-6;
      double worst = 0;
      for (size_t i = 0; i < param.size(); i += 3) {
        const double keep = param[i];
        param[i] = keep + h;
        const double up = dot(conv2dReference(x, c.n, c.h, c.w, s, w, b), r);
        param[i] = keep - h;
        const double down = dot(conv2dReference(x, c.n, c.h, c.w, s, w, b), r);
        param[i] = keep;
        const double fd = (up - down) / (2 * h);
        worst = std::max(worst, std::abs(fd - analytic[i]) / std::max(1e-3, std::abs(analytic[i])));
      }
      INFO(what << " worst relative error " << worst);
      CHECK(worst <= 1e-3);
    };
    check(x, g.dx, "dx");
    check(w, g.dWeight, "dW");
    if (s.bias) check(b, g.dBias, "db");
  }
}

namespace {
// One forward and backward of `c` on the device against the reference; the worst norm-relative
// errors (sums of many signed terms cancel to near zero in places, where a per-value relative
// error measures float rounding, not the kernel) of y, dx, dW and db, after `passes` backward passes (more than one:
// accumulated).
struct DeviceErrors {
  double y = 0, dx = 0, dW = 0, db = 0;
};
DeviceErrors runOnDevice(const Case& c, const ConvOptions& options, int passes = 1) {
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

TEST_CASE("conv2d: both device paths equal the reference, forward and backward", "[nn]") {
  for (ConvAlgorithm algorithm : {ConvAlgorithm::Packed, ConvAlgorithm::ClBlast})
    for (const Case& c : kCases) {
      INFO(convAlgorithmName(algorithm) << ": " << c.name);
      checkDevice(runOnDevice(c, {algorithm}));
    }
}

TEST_CASE("conv2d: the packed path gives the same result one image per chunk, and accumulates", "[nn]") {
  for (const Case& c : kCases) {
    INFO(c.name);
    ConvOptions oneImage{ConvAlgorithm::Packed, 1};  // a budget of 1 byte: every chunk is one image
    checkDevice(runOnDevice(c, oneImage));
    checkDevice(runOnDevice(c, {ConvAlgorithm::Packed}, 2));
  }
  checkDevice(runOnDevice(kCases[1], {ConvAlgorithm::ClBlast}, 2));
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
    for (size_t k = 0; k < std::size(kCases); ++k) {
      const Case& c = kCases[k];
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
