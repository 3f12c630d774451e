// The U, V base of a generator with temporal context (host/nn/context_mean.hpp, --uv-base mean):
// the device against the C++ reference, its backward against central differences, a G with
// that base and no residual giving tuv smooth's temporal mean (host/metrics/temporal_mean.hpp),
// and refused shapes.
#include <catch2/catch.hpp>

#include <random>

#include "host/core/errors.hpp"
#include "host/metrics/temporal_mean.hpp"
#include "host/networks/inference.hpp"
#include "host/nn/context_mean.hpp"
#include "tests/helpers.hpp"
#include "tests/networks/checks.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
constexpr int kN = 2, kH = 4, kW = 5, kPlane = kH * kW, kParts = 5, kFrames = 3;

// N x frames (parts + 2) x plane: each frame's pixel one-hot in part 0..3 (few parts, so that
// frames often agree), U, V random in [0, 1].
std::vector<double> stackedInput(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> part(0, 3);
  std::uniform_real_distribution<double> uv(0, 1);
  std::vector<double> x(size_t(kN) * kFrames * (kParts + 2) * kPlane, 0.0);
  for (size_t image = 0; image < size_t(kN) * kFrames; ++image)
    for (int p = 0; p < kPlane; ++p) {
      const size_t at = image * (kParts + 2) * kPlane + p;
      x[at + size_t(part(rng)) * kPlane] = 1;
      x[at + size_t(kParts) * kPlane] = uv(rng);
      x[at + size_t(kParts + 1) * kPlane] = uv(rng);
    }
  return x;
}
}  // namespace

TEST_CASE("context mean: the device's base equals the reference, and frame t's U, V on the background", "[nn]") {
  TensorPool pool(testDevice());
  ContextMean mean(pool.device(), kFrames, kParts);
  const std::vector<double> x = stackedInput(1);
  const Tensor in = Tensor::fromHost(pool, {{kN, kFrames * (kParts + 2), kH, kW}, {x.begin(), x.end()}});
  Tensor base(pool, {kN, 2, kH, kW});
  mean.forward(in, base);
  const std::vector<double> expected = contextMeanReference(x, kN, kPlane, kFrames, kParts);
  CHECK(worstNormRelative(base.download(), expected) <= 1e-6);
  // The reference worked again from the definition, at every pixel (U).
  int counted = 0, background = 0;
  for (int b = 0; b < kN; ++b)
    for (int p = 0; p < kPlane; ++p) {
      auto at = [&](int f, int c) { return x[((size_t(b) * kFrames + f) * (kParts + 2) + c) * kPlane + p]; };
      int part = 0;
      while (at(0, part) == 0) ++part;
      double sum = 0;
      int n = 0;
      for (int f = 0; f < (part == 0 ? 1 : kFrames); ++f)
        if (at(f, part) == 1) sum += at(f, kParts), ++n;
      INFO("image " << b << " pixel " << p << " part " << part);
      REQUIRE(expected[(size_t(b) * 2) * kPlane + p] == Approx(sum / n));
      counted += n > 1, background += part == 0;
    }
  CHECK(counted > 5);  // the pixels test more than frame t alone
  CHECK(background > 5);
}

TEST_CASE("context mean: its backward adds to the frames' U, V what central differences give, nothing to parts",
          "[nn]") {
  TensorPool pool(testDevice());
  ContextMean mean(pool.device(), kFrames, kParts);
  const std::vector<double> x = stackedInput(2);
  const std::vector<int64_t> shape{kN, kFrames * (kParts + 2), kH, kW};
  const Tensor in = Tensor::fromHost(pool, {shape, {x.begin(), x.end()}});
  const std::vector<float> dBase = randomFloats(size_t(kN) * 2 * kPlane, 3), before = randomFloats(x.size(), 4);
  Tensor dIn = Tensor::fromHost(pool, {shape, before});
  mean.backwardAccumulate(in, Tensor::fromHost(pool, {{kN, 2, kH, kW}, dBase}), dIn);
  std::vector<double> added = toDouble(dIn.download());
  for (size_t i = 0; i < added.size(); ++i) {
    added[i] -= before[i];
    if (i / kPlane % (kParts + 2) < size_t(kParts)) REQUIRE(added[i] == 0);  // a part channel
  }
  const Directional d = directionalCheck(
      [&](const Tensors& moved) {
        return dot(contextMeanReference(moved[0], kN, kPlane, kFrames, kParts), toDouble(dBase));
      },
      {x}, {added}, 5, 1e-4);
  INFO("device " << d.analytic << ", central difference " << d.numeric);
  CHECK(std::abs(d.analytic - d.numeric) <= 1e-4 * std::abs(d.numeric));
}

TEST_CASE("context mean: a G on it with no residual and a part skip gives tuv smooth's temporal mean", "[nn]") {
  TensorPool pool(testDevice());
  GeneratorShape shape = smallGenerator(4, 1);
  shape.context = 2;
  shape.partSkip = 6;
  shape.meanBase = true;
  Generator g(pool, shape, 7);
  for (const auto& [name, t] : g.namedParameters())
    if (name.rfind("output.", 0) == 0) t->upload(std::vector<float>(t->count(), 0.0f));
  std::mt19937 rng(8);
  std::vector<UvMap> sequence;  // frames t-2 .. t+2
  for (int f = 0; f < 5; ++f) sequence.push_back(randomUvMap(9, 7, 3, 0.8, rng));
  const std::vector<size_t> order = contextFrames(2, sequence.size(), 2);  // t, t-1, t-2, t+1, t+2
  std::vector<UvMap> input;
  for (size_t f : order) input.push_back(sequence[f]);
  const UvMap generated = generateIuv(pool, g, input, InferenceOptions{});
  const UvMap expected = temporalMean(sequence, 2);
  int averaged = 0;
  for (int y = 0; y < expected.height(); ++y)
    for (int x = 0; x < expected.width(); ++x) {
      INFO("pixel " << x << ", " << y);
      REQUIRE(generated.part.at<uint8_t>(y, x) == expected.part.at<uint8_t>(y, x));
      const cv::Vec2f e = expected.uv.at<cv::Vec2f>(y, x), o = generated.uv.at<cv::Vec2f>(y, x);
      REQUIRE(o[0] == Approx(e[0]).margin(1e-6));
      REQUIRE(o[1] == Approx(e[1]).margin(1e-6));
      averaged += e != sequence[2].uv.at<cv::Vec2f>(y, x);
    }
  CHECK(averaged > 5);
}

TEST_CASE("context mean: inputs of other shapes are refused, and a G with it needs context and parts",
          "[nn][bad-input]") {
  TensorPool pool(testDevice());
  ContextMean mean(pool.device(), kFrames, kParts);
  Tensor oneFrame(pool, {1, kParts + 2, 3, 3}), whole(pool, {1, kFrames * (kParts + 2), 3, 3}),
      base(pool, {1, 2, 3, 3}), wrongBase(pool, {1, 2, 3, 4});
  CHECK_THROWS_WITH(mean.forward(oneFrame, base), Catch::Contains("has not 3 frames of 5 parts"));
  CHECK_THROWS_WITH(mean.forward(whole, wrongBase), Catch::Contains("base of shape"));
  CHECK_THROWS_WITH(mean.backwardAccumulate(whole, base, oneFrame), Catch::Contains("input gradient"));
  CHECK_THROWS_AS(ContextMean(pool.device(), 0, kParts), Error);
  GeneratorShape shape = smallGenerator(4, 1);
  shape.meanBase = true;
  CHECK_THROWS_WITH(Generator(pool, shape, 1), Catch::Contains("mean base only with context"));
  shape.context = 1;
  shape.partsIn = false;
  shape.partSkip = 0;
  CHECK_THROWS_AS(Generator(pool, shape, 1), Error);
}

}  // namespace tuv::test
