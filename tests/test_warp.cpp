// Warp kernels (kernels/warp.cl) against their C++ reference and against cv::remap.
#include <catch2/catch.hpp>

#include <cstring>

#include <opencv2/imgproc.hpp>

#include "host/warp/warp.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
bool sameBits(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() &&
         std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}
}  // namespace

TEST_CASE("gather matches the C++ reference in every sampling mode", "[warp]") {
  std::mt19937 rng(1);
  WarpKernels warp(testDevice());
  const AtlasLayout atlas = AtlasLayout::densePose(16);
  const UvMap uv = randomUvMap(61, 47, 24, 0.8, rng);
  cv::Mat texture = randomImage(atlas.size(), rng);
  // Some holes, so the coverage-aware bilinear path is exercised.
  for (int i = 0; i < 300; ++i) texture.at<cv::Vec4f>(rng() % texture.rows, rng() % texture.cols)[3] = 0;
  const cv::Mat bgImage = randomImage(uv.size(), rng);
  for (Sampling s : {Sampling::Bilinear, Sampling::Nearest, Sampling::Truncate}) {
    for (const Background& bg : {Background{nullptr, cv::Scalar(1, 0.5, 0, 1)}, Background{&bgImage, {}}}) {
      const cv::Mat ref = gatherReference(uv, texture, atlas, s, bg);
      const cv::Mat got = warp.gather(uv, texture, atlas, s, bg);
      INFO("sampling " << static_cast<int>(s));
      CHECK(maxAbsDiff(got, ref) <= (s == Sampling::Bilinear ? 1e-5 : 0.0));
    }
  }
}

TEST_CASE("bilinear gather matches a per-tile cv::remap within 1e-4", "[warp]") {
  std::mt19937 rng(2);
  WarpKernels warp(testDevice());
  const AtlasLayout atlas = AtlasLayout::densePose(24);
  // cv::remap snaps coordinates to 1/32 of a pixel (INTER_BITS = 5): UVs on that grid make the
  // two definitions the same function, so any difference is a bug, not rounding.
  const UvMap uv = randomUvMap(80, 64, 24, 0.9, rng, 1.0f / (32 * (atlas.tile - 1)));
  const cv::Mat texture = randomImage(atlas.size(), rng);
  const cv::Mat got = warp.gather(uv, texture, atlas, Sampling::Bilinear);
  double worst = 0;
  for (int p = 1; p <= 24; ++p) {
    cv::Mat mapX(uv.size(), CV_32F, cv::Scalar(0)), mapY(uv.size(), CV_32F, cv::Scalar(0));
    for (int y = 0; y < uv.height(); ++y)
      for (int x = 0; x < uv.width(); ++x) {
        if (uv.part.at<uint8_t>(y, x) != p) continue;
        const cv::Vec2f t = uv.uv.at<cv::Vec2f>(y, x);
        mapX.at<float>(y, x) = t[0] * (atlas.tile - 1);
        mapY.at<float>(y, x) = (1 - t[1]) * (atlas.tile - 1);
      }
    cv::Mat remapped;
    cv::remap(texture(atlas.tileRect(p)).clone(), remapped, mapX, mapY, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    for (int y = 0; y < uv.height(); ++y)
      for (int x = 0; x < uv.width(); ++x)
        if (uv.part.at<uint8_t>(y, x) == p)
          worst = std::max(worst, cv::norm(got.at<cv::Vec4f>(y, x) - remapped.at<cv::Vec4f>(y, x), cv::NORM_INF));
  }
  CHECK(worst <= 1e-4);
}

TEST_CASE("splat matches the C++ reference within 1e-5 in every mode", "[warp]") {
  std::mt19937 rng(3);
  WarpKernels warp(testDevice());
  const AtlasLayout atlas = AtlasLayout::densePose(16);
  const UvMap uv = randomUvMap(96, 80, 24, 0.7, rng);
  const cv::Mat image = randomImage(uv.size(), rng);
  for (Sampling s : {Sampling::Bilinear, Sampling::Nearest, Sampling::Truncate}) {
    INFO("sampling " << static_cast<int>(s));
    const cv::Mat ref = splatReference(image, uv, atlas, s);
    const cv::Mat got = warp.splat(image, uv, atlas, s);
    CHECK(maxAbsDiff(got, ref) <= (s == Sampling::Truncate ? 0.0 : 1e-5));
  }
}

TEST_CASE("splat on a single chart and with one pixel per texel", "[warp]") {
  std::mt19937 rng(4);
  WarpKernels warp(testDevice());
  const AtlasLayout chart = AtlasLayout::singleChart(32);
  const UvMap uv = randomUvMap(40, 40, 1, 1.0, rng);
  const cv::Mat image = randomImage(uv.size(), rng);
  CHECK(maxAbsDiff(warp.splat(image, uv, chart, Sampling::Bilinear),
                   splatReference(image, uv, chart, Sampling::Bilinear)) <= 1e-5);
  UvMap bad = uv.clone();
  bad.part.at<uint8_t>(3, 3) = 2;  // a part the single chart does not have
  CHECK_THROWS_WITH(warp.splat(image, bad, chart, Sampling::Bilinear), Catch::Contains("only 1 tiles"));
}

TEST_CASE("a bijective map round-trips through splat and gather within 0.5/255", "[warp]") {
  // 4 parts of 32 x 32 pixels, each pixel on its own texel centre of a 32-texel tile.
  const int n = 32;
  const AtlasLayout atlas = AtlasLayout::densePose(n);
  UvMap uv(2 * n, 2 * n);
  for (int y = 0; y < 2 * n; ++y)
    for (int x = 0; x < 2 * n; ++x) {
      uv.part.at<uint8_t>(y, x) = static_cast<uint8_t>(1 + (y / n) + 2 * (x / n));
      uv.uv.at<cv::Vec2f>(y, x) = cv::Vec2f((x % n) / float(n - 1), 1.0f - (y % n) / float(n - 1));
    }
  std::mt19937 rng(5);
  const cv::Mat image = randomImage(uv.size(), rng);
  WarpKernels warp(testDevice());
  // Not Truncate: int(x / 31 * 31) can land one texel low, so --compat is not a bijection.
  for (Sampling s : {Sampling::Bilinear, Sampling::Nearest}) {
    const cv::Mat texture = warp.splat(image, uv, atlas, s);
    const cv::Mat back = warp.gather(uv, texture, atlas, s);
    INFO("sampling " << static_cast<int>(s));
    CHECK(maxAbsDiff(back, image) <= 0.5 / 255);
  }
}

TEST_CASE("warps are deterministic: the same bits on every run and on each device", "[warp]") {
  std::mt19937 rng(6);
  const AtlasLayout atlas = AtlasLayout::densePose(20);
  // Many pixels onto few texels: thousands of atomic additions race on each texel.
  UvMap uv = randomUvMap(200, 150, 3, 1.0, rng);
  const cv::Mat image = randomImage(uv.size(), rng);
  WarpKernels first(testDevice(0));
  const cv::Mat a = first.splat(image, uv, atlas, Sampling::Bilinear);
  for (int run = 0; run < 3; ++run) CHECK(sameBits(first.splat(image, uv, atlas, Sampling::Bilinear), a));
  WarpKernels second(testDevice(1));
  CHECK(sameBits(second.splat(image, uv, atlas, Sampling::Bilinear), a));
  CHECK(sameBits(second.gather(uv, a, atlas, Sampling::Bilinear), first.gather(uv, a, atlas, Sampling::Bilinear)));
  CHECK(sameBits(second.splat(image, uv, atlas, Sampling::Truncate), first.splat(image, uv, atlas, Sampling::Truncate)));
}
