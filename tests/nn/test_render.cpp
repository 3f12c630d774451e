// The differentiable render (host/nn/render.hpp) beyond the op table (tests/nn/test_ops.cpp: the
// device against the reference, the reference's gradients against central differences): the
// forward against the warp's gather, the same bits every run, Accumulate, refusals.
#include <catch2/catch.hpp>

#include <cstring>

#include "host/core/errors.hpp"
#include "host/nn/render.hpp"
#include "host/warp/warp.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/layer_checks.hpp"
#include "tests/nn/render_inputs.hpp"

namespace tuv::test {

namespace {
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
