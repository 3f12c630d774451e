// The differentiable render (host/nn/render.hpp): the reference's gradients against central
// finite differences, the device against the reference, the forward against the warp's gather,
// the same bits every run, refusals. The device's gradients are measured norm-relative
// (worstNormRelative): dUV is a difference of the footprint's texels and dTexture a sum of
// pixels' terms of both signs, values near 0 carry errors of the terms' size, not their own.
#include <catch2/catch.hpp>

#include <cstring>

#include "host/core/errors.hpp"
#include "host/nn/render.hpp"
#include "host/warp/warp.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
const std::array<double, 3> kBackground = {0.2, 0.4, 0.6};
const std::array<float, 3> kBackgroundF = {0.2f, 0.4f, 0.6f};

// A coordinate whose texel position lies inside a cell, at least 0.15 texel from its grid
// lines (finite differences across one, or across a clamp, measure nothing), or one outside
// [0, 1] (clamped: a constant). `flip` for V, whose row is (1 - V)(tile - 1).
double coordinate(std::mt19937& rng, int tile, bool flip) {
  std::uniform_real_distribution<double> u(0, 1);
  if (u(rng) < 0.1) return u(rng) < 0.5 ? -0.2 : 1.3;
  const int cell = std::uniform_int_distribution<int>(0, tile - 2)(rng);
  const double t = (cell + 0.15 + 0.7 * u(rng)) / (tile - 1);
  return flip ? 1 - t : t;
}

// Parts 0..P (a fifth background); textures in [0, 1]; coverage 1, 0.5 or 0 (a hole).
RenderInputs randomInputs(const AtlasLayout& atlas, int n, int h, int w, bool withCoverage, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  RenderInputs in{n, h, w, {}, {}, {}, {}};
  const size_t pixels = size_t(n) * h * w, texPlane = size_t(atlas.width()) * atlas.height();
  for (size_t i = 0; i < pixels; ++i)
    in.part.push_back(u(rng) < 0.2 ? 0 : std::uniform_int_distribution<int>(1, atlas.parts())(rng));
  in.uv.resize(2 * pixels);
  for (int b = 0; b < n; ++b)
    for (int q = 0; q < h * w; ++q) {
      in.uv[(2 * b) * h * w + q] = coordinate(rng, atlas.tile, false);
      in.uv[(2 * b + 1) * h * w + q] = coordinate(rng, atlas.tile, true);
    }
  for (size_t i = 0; i < kRenderChannels * texPlane; ++i) in.texture.push_back(u(rng));
  if (withCoverage)
    for (size_t i = 0; i < texPlane; ++i) {
      const double r = u(rng);
      in.coverage.push_back(r < 0.15 ? 0.0 : r < 0.3 ? 0.5 : 1.0);
    }
  return in;
}

std::vector<float> toFloat(const std::vector<double>& v) { return {v.begin(), v.end()}; }

// The inputs as the device holds them (floats), and the reference's inputs made of those floats.
struct DeviceInputs {
  Tensor uv, part, texture, coverage;
  RenderInputs exact;
  DeviceInputs(TensorPool& pool, const AtlasLayout& atlas, RenderInputs in)
      : uv(pool, {in.n, 2, in.h, in.w}),
        part(pool, {in.n, 1, in.h, in.w}),
        texture(pool, {kRenderChannels, atlas.height(), atlas.width()}),
        coverage(pool, {1, atlas.height(), atlas.width()}),
        exact(std::move(in)) {
    for (auto* v : {&exact.uv, &exact.part, &exact.texture, &exact.coverage}) *v = toDouble(toFloat(*v));
    uv.upload(toFloat(exact.uv));
    part.upload(toFloat(exact.part));
    texture.upload(toFloat(exact.texture));
    if (!exact.coverage.empty()) coverage.upload(toFloat(exact.coverage));
  }
  const Tensor* coverageOrNull() const { return exact.coverage.empty() ? nullptr : &coverage; }
};

bool sameBits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}
}  // namespace

TEST_CASE("render: the reference's dUV and dTexture agree with central finite differences", "[nn]") {
  const AtlasLayout atlas = AtlasLayout::densePose(6);
  for (const bool withCoverage : {false, true}) {
    const RenderInputs in = randomInputs(atlas, 2, 5, 4, withCoverage, withCoverage ? 11 : 12);
    const std::vector<double> dImage =
        toDouble(randomFloats(size_t(in.n) * 3 * in.h * in.w, 13));  // L = dImage . image
    const RenderGradients g = renderBackwardReference(in, atlas, dImage);
    const auto byUv = [&](const std::vector<double>& uv) {
      RenderInputs x = in;
      x.uv = uv;
      return dot(dImage, renderReference(x, atlas, kBackground));
    };
    const auto byTexture = [&](const std::vector<double>& texture) {
      RenderInputs x = in;
      x.texture = texture;
      return dot(dImage, renderReference(x, atlas, kBackground));
    };
    const double worstUv = worstRelative(numericGradient(byUv, in.uv, 1e-6), g.dUv);
    const double worstTexture = worstRelative(numericGradient(byTexture, in.texture), g.dTexture);
    double largestUv = 0;
    for (double d : g.dUv) largestUv = std::max(largestUv, std::abs(d));
    INFO((withCoverage ? "with" : "without") << " coverage, worst relative: dUV " << worstUv << " (largest |dUV| "
                                             << largestUv << "), dTexture " << worstTexture);
    CHECK(largestUv > 0.1);  // the gradients are not all 0
    CHECK(worstUv <= 1e-3);
    CHECK(worstTexture <= 1e-3);
  }
}

TEST_CASE("render: device forward and backward equal the reference", "[nn]") {
  TensorPool pool(testDevice());
  const AtlasLayout atlas = AtlasLayout::densePose(16);
  Render render(pool, atlas, kBackgroundF);
  for (const bool withCoverage : {false, true}) {
    RenderInputs in = randomInputs(atlas, 3, 20, 24, withCoverage, withCoverage ? 21 : 22);
    in.part[5] = 2.5;  // not a part: the background
    in.part[6] = 25;
    DeviceInputs d(pool, atlas, in);
    Tensor image(pool, {in.n, 3, in.h, in.w}), dUv(pool, d.uv.shape()), dTexture(pool, d.texture.shape());
    const std::vector<float> dImageValues = randomFloats(image.count(), 23);
    Tensor dImage = Tensor::fromHost(pool, {image.shape(), dImageValues});
    render.forward(d.uv, d.part, d.texture, image, d.coverageOrNull());
    render.backward(d.uv, d.part, d.texture, dImage, dUv, dTexture, GradientMode::Overwrite, d.coverageOrNull());
    const RenderGradients g = renderBackwardReference(d.exact, atlas, toDouble(dImageValues));
    const NamedErrors errors = {
        {"image (relative, floor 1e-3)", worstRelative(image.download(), renderReference(d.exact, atlas, kBackground))},
        {"dUV (norm-relative)", worstNormRelative(dUv.download(), g.dUv)},
        {"dTexture (norm-relative)", worstNormRelative(dTexture.download(), g.dTexture)}};
    INFO((withCoverage ? "with" : "without") << " coverage");
    checkErrors(errors, 1e-4);
  }
}

TEST_CASE("render: the forward equals the warp's bilinear gather of the same atlas", "[nn]") {
  std::mt19937 rng(31);
  const AtlasLayout atlas = AtlasLayout::densePose(16);
  const UvMap map = randomUvMap(40, 24, atlas.parts(), 0.8, rng);
  cv::Mat texture = randomImage(atlas.size(), rng);
  std::uniform_real_distribution<float> u(0, 1);
  for (auto it = texture.begin<cv::Vec4f>(); it != texture.end<cv::Vec4f>(); ++it) {
    const float r = u(rng);
    (*it)[3] = r < 0.15f ? 0.0f : r < 0.3f ? 0.5f : 1.0f;  // holes and half weights
  }
  Background bg;
  bg.color = cv::Scalar(kBackground[0], kBackground[1], kBackground[2], 1);
  WarpKernels warp(testDevice());
  const cv::Mat byWarp = warp.gather(map, texture, atlas, Sampling::Bilinear, bg);
  const cv::Mat byWarpReference = gatherReference(map, texture, atlas, Sampling::Bilinear, bg);

  // The same inputs as tensors: uv and part planes, the atlas's B, G, R and its alpha.
  const int h = map.height(), w = map.width(), texPlane = atlas.width() * atlas.height();
  std::vector<float> uv(2 * h * w), part(h * w), colours(3 * texPlane), coverage(texPlane);
  for (int i = 0; i < h * w; ++i) {
    const cv::Vec2f p = map.uv.at<cv::Vec2f>(i / w, i % w);
    uv[i] = p[0];
    uv[h * w + i] = p[1];
    part[i] = map.part.at<uint8_t>(i / w, i % w);
  }
  for (int t = 0; t < texPlane; ++t) {
    const cv::Vec4f c = texture.at<cv::Vec4f>(t / atlas.width(), t % atlas.width());
    for (int ch = 0; ch < 3; ++ch) colours[ch * texPlane + t] = c[ch];
    coverage[t] = c[3];
  }
  TensorPool pool(testDevice());
  Tensor uvT = Tensor::fromHost(pool, {{1, 2, h, w}, uv}), partT = Tensor::fromHost(pool, {{1, 1, h, w}, part});
  Tensor textureT = Tensor::fromHost(pool, {{3, atlas.height(), atlas.width()}, colours});
  Tensor coverageT = Tensor::fromHost(pool, {{1, atlas.height(), atlas.width()}, coverage});
  Tensor image(pool, {1, 3, h, w});
  Render render(pool, atlas, kBackgroundF);
  render.forward(uvT, partT, textureT, image, &coverageT);
  const std::vector<float> rendered = image.download();
  double worstWarp = 0, worstWarpReference = 0;
  for (int i = 0; i < h * w; ++i)
    for (int ch = 0; ch < 3; ++ch) {
      const float r = rendered[ch * h * w + i];
      worstWarp = std::max(worstWarp, double(std::abs(r - byWarp.at<cv::Vec4f>(i / w, i % w)[ch])));
      worstWarpReference =
          std::max(worstWarpReference, double(std::abs(r - byWarpReference.at<cv::Vec4f>(i / w, i % w)[ch])));
    }
  INFO("largest difference: to the warp's gather " << worstWarp << ", to its reference " << worstWarpReference);
  CHECK(worstWarp <= 1e-6);  // colours in [0, 1]: a few float roundings
  CHECK(worstWarpReference <= 1e-6);
}

TEST_CASE("render: the backward gives the same bits every run, and Accumulate adds", "[nn]") {
  TensorPool pool(testDevice());
  // One 8 x 8 chart under 2 x 32 x 32 pixels: about 32 pixels add into each texel.
  const AtlasLayout atlas = AtlasLayout::singleChart(8);
  RenderInputs in = randomInputs(atlas, 2, 32, 32, true, 41);
  DeviceInputs d(pool, atlas, in);
  Render render(pool, atlas);
  Tensor dUv(pool, d.uv.shape()), dTexture(pool, d.texture.shape());
  const std::vector<float> dImageValues = randomFloats(size_t(in.n) * 3 * in.h * in.w, 42);
  Tensor dImage = Tensor::fromHost(pool, {{in.n, 3, in.h, in.w}, dImageValues});
  std::vector<float> firstUv, firstTexture;
  for (int run = 0; run < 2; ++run) {
    render.backward(d.uv, d.part, d.texture, dImage, dUv, dTexture, GradientMode::Overwrite, &d.coverage);
    if (run == 0) {
      firstUv = dUv.download();
      firstTexture = dTexture.download();
    }
  }
  CHECK(sameBits(dUv.download(), firstUv));
  CHECK(sameBits(dTexture.download(), firstTexture));
  const RenderGradients g = renderBackwardReference(d.exact, atlas, toDouble(dImageValues));
  const double worstTexture = worstNormRelative(firstTexture, g.dTexture);
  INFO("dTexture of 32 terms a texel, worst norm-relative " << worstTexture);
  CHECK(worstTexture <= 1e-4);
  render.backward(d.uv, d.part, d.texture, dImage, dUv, dTexture, GradientMode::Accumulate, &d.coverage);
  std::vector<float> twice = firstTexture;
  for (float& v : twice) v *= 2;
  CHECK(sameBits(dTexture.download(), twice));
}

TEST_CASE("render: inputs that do not fit the atlas or each other are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  const AtlasLayout atlas = AtlasLayout::densePose(8);
  CHECK_THROWS_AS(Render(pool, AtlasLayout::singleChart(1)), Error);
  Render render(pool, atlas);
  Tensor uv(pool, {2, 2, 4, 5}), part(pool, {2, 1, 4, 5}), texture(pool, {3, 48, 32}), image(pool, {2, 3, 4, 5});
  Tensor dUv(pool, {2, 2, 4, 5}), dTexture(pool, {3, 48, 32}), dImage(pool, {2, 3, 4, 5});
  Tensor uv3(pool, {2, 3, 4, 5}), partWide(pool, {2, 1, 4, 6}), part2(pool, {2, 2, 4, 5}), flat(pool, {40});
  Tensor textureRgba(pool, {4, 48, 32}), textureSmall(pool, {3, 32, 32}), coverage2(pool, {2, 48, 32});
  Tensor image4(pool, {2, 4, 4, 5}), dUvOther(pool, {2, 2, 5, 4}), dTextureOther(pool, {3, 48, 31});
  CHECK_THROWS_WITH(render.forward(uv3, part, texture, image), Catch::Contains("uv"));
  CHECK_THROWS_WITH(render.forward(flat, part, texture, image), Catch::Contains("uv"));
  CHECK_THROWS_WITH(render.forward(uv, partWide, texture, image), Catch::Contains("part"));
  CHECK_THROWS_WITH(render.forward(uv, part2, texture, image), Catch::Contains("part"));
  CHECK_THROWS_WITH(render.forward(uv, part, textureRgba, image), Catch::Contains("texture"));
  CHECK_THROWS_WITH(render.forward(uv, part, textureSmall, image), Catch::Contains("texture"));
  CHECK_THROWS_WITH(render.forward(uv, part, texture, image, &coverage2), Catch::Contains("coverage"));
  CHECK_THROWS_WITH(render.forward(uv, part, texture, image4), Catch::Contains("image"));
  CHECK_THROWS_WITH(render.backward(uv, part, texture, image4, dUv, dTexture), Catch::Contains("image gradient"));
  CHECK_THROWS_WITH(render.backward(uv, part, texture, dImage, dUvOther, dTexture), Catch::Contains("uv gradient"));
  CHECK_THROWS_WITH(render.backward(uv, part, texture, dImage, dUv, dTextureOther),
                    Catch::Contains("texture gradient"));
  CHECK_NOTHROW(render.backward(uv, part, texture, dImage, dUv, dTexture));
}

}  // namespace tuv::test
