// The quality measures (host/metrics/metrics.hpp) on inputs with a known answer.
#include <catch2/catch.hpp>

#include <cstring>

#include <opencv2/imgproc.hpp>

#include "host/bench/warp_routine.hpp"
#include "host/metrics/metrics.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
// A textured 8-bit image that optical flow can follow.
cv::Mat texturedImage(cv::Size size, uint32_t seed) {
  cv::RNG rng(seed);
  cv::Mat noise(size, CV_32FC3);
  rng.fill(noise, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 2.5);
  cv::normalize(noise, noise, 20, 220, cv::NORM_MINMAX);
  cv::Mat out;
  noise.convertTo(out, CV_8UC3);
  return out;
}

cv::Mat shifted(const cv::Mat& img, double dx, double dy) {
  cv::Mat out;
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::warpAffine(img, out, m, img.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return out;
}
}  // namespace

TEST_CASE("PSNR and SSIM: known answers", "[metrics]") {
  const cv::Mat a = texturedImage({64, 48}, 1);
  const cv::Mat mask(a.size(), CV_8UC1, cv::Scalar(255));
  cv::Mat b;
  cv::add(a, cv::Scalar::all(4), b);  // values stay within 20..224: no saturation
  // Every channel differs by 4: PSNR = 10 log10(255^2 / 16).
  CHECK(foregroundPsnr(a, b, mask) == Approx(10 * std::log10(65025.0 / 16)).epsilon(1e-9));
  CHECK(std::isinf(foregroundPsnr(a, a, mask)));
  CHECK(std::isnan(foregroundPsnr(a, b, cv::Mat(a.size(), CV_8UC1, cv::Scalar(0)))));
  CHECK(ssim(a, a) == Approx(1.0).epsilon(1e-12));
  // A constant offset leaves structure and contrast: SSIM = luminance term only, just below 1.
  const double s = ssim(a, b);
  CHECK(s < 1);
  CHECK(s > 0.99);
  // Noise lowers it a lot.
  cv::Mat noisy = a.clone();
  cv::RNG rng(3);
  cv::Mat n(a.size(), CV_8UC3);
  rng.fill(n, cv::RNG::UNIFORM, 0, 120);
  cv::add(noisy, n, noisy);
  CHECK(ssim(a, noisy) < 0.6);
}

TEST_CASE("SSIM's loops give the bits of its matrix expressions", "[metrics]") {
  // Wang et al.'s formula as OpenCV matrix expressions, the form the loops replaced.
  auto expressions = [](const cv::Mat& a8, const cv::Mat& b8) {
    cv::Mat a, b;
    a8.convertTo(a, CV_64F);
    b8.convertTo(b, CV_64F);
    const cv::Scalar c1 = cv::Scalar::all(std::pow(0.01 * 255, 2)), c2 = cv::Scalar::all(std::pow(0.03 * 255, 2));
    auto blur = [](const cv::Mat& m) {
      cv::Mat out;
      cv::GaussianBlur(m, out, cv::Size(11, 11), 1.5);
      return out;
    };
    const cv::Mat ma = blur(a), mb = blur(b);
    const cv::Mat va = blur(a.mul(a)) - ma.mul(ma), vb = blur(b.mul(b)) - mb.mul(mb), cov = blur(a.mul(b)) - ma.mul(mb);
    cv::Mat map;
    cv::divide((2 * ma.mul(mb) + c1).mul(2 * cov + c2), (ma.mul(ma) + mb.mul(mb) + c1).mul(va + vb + c2), map);
    const cv::Scalar m = cv::mean(map);
    return (m[0] + m[1] + m[2]) / 3;
  };
  const cv::Mat a = texturedImage({70, 50}, 7), b = shifted(a, 1, 2);
  for (const cv::Mat& other : {a, b, cv::Mat(a.size(), CV_8UC3, cv::Scalar::all(0))}) {
    const double loops = ssim(a, other), reference = expressions(a, other);
    CHECK(std::memcmp(&loops, &reference, sizeof(double)) == 0);
  }
}

TEST_CASE("tOF: zero for the same motion, the shift when the output stands still", "[metrics]") {
  const cv::Mat a = texturedImage({96, 96}, 2);
  const cv::Mat moved = shifted(a, 2, 0);
  // Same frames as the reference: no difference.
  CHECK(temporalFlowError(a, moved, a, moved) < 1e-6);
  // The output freezes while the reference moves 2 px: tOF is about 2.
  const double frozen = temporalFlowError(a, a, a, moved);
  INFO("tOF of a frozen output " << frozen);
  CHECK(frozen == Approx(2.0).margin(0.3));
}

TEST_CASE("T-diff: zero for a still sequence, the flicker's size for a flickering one, motion followed", "[metrics]") {
  const AtlasLayout atlas = AtlasLayout::densePose(64);
  // A 40 x 40 patch of part 1 mapping one pixel to one texel.
  auto uvAt = [&](int ox) {
    UvMap uv(64, 48);
    for (int y = 4; y < 44; ++y)
      for (int x = 4; x < 44; ++x) {
        uv.part.at<uint8_t>(y, x + ox) = 1;
        uv.uv.at<cv::Vec2f>(y, x + ox) = {(x + 10) / 63.0f, 1 - (y + 10) / 63.0f};
      }
    return uv;
  };
  const cv::Mat render = texturedImage({64, 48}, 4);
  const UvMap still = uvAt(0);
  const TDiff zero = temporalDifference(still, still, render, render, atlas);
  CHECK(zero.pixels == 40 * 40);
  CHECK(zero.mean < 1e-6);
  // The same UVs, the render 6 levels brighter everywhere: 3 channels x 6.
  cv::Mat brighter;
  cv::add(render, cv::Scalar::all(6), brighter);
  CHECK(temporalDifference(still, still, render, brighter, atlas).mean == Approx(18).margin(0.5));
  // The surface moves 3 px right and the render moves with it: the UVs explain the motion.
  const UvMap moved = uvAt(3);
  const cv::Mat renderMoved = shifted(render, 3, 0);
  const TDiff followed = temporalDifference(still, moved, render, renderMoved, atlas);
  // ... while a render that does not move does not match the motion.
  const TDiff notFollowed = temporalDifference(still, moved, render, render, atlas);
  INFO("T-diff followed " << followed.mean << ", not followed " << notFollowed.mean);
  CHECK(followed.mean < 2);
  CHECK(notFollowed.mean > 10 * followed.mean);
  // A part that comes into view has no motion: its pixels are counted apart, not compared.
  UvMap withHand = still.clone();
  for (int y = 4; y < 14; ++y)
    for (int x = 50; x < 60; ++x) {
      withHand.part.at<uint8_t>(y, x) = 2;
      withHand.uv.at<cv::Vec2f>(y, x) = {0.5f, 0.5f};
    }
  const TDiff appearing = temporalDifference(still, withHand, render, render, atlas);
  CHECK(appearing.unseen == 100);
  CHECK(appearing.pixels == 40 * 40);
  CHECK(appearing.mean < 1e-6);
}

TEST_CASE("T-diff's motion on the host gives the bits of the device's gather", "[metrics]") {
  std::mt19937 rng(41);
  const bench::WarpRoutine splat{bench::WarpDirection::Splat, Sampling::Bilinear, {}};
  for (const AtlasLayout& atlas : {AtlasLayout::densePose(32), AtlasLayout::densePose(1)}) {
    const bench::WarpInputs a = splat.randomInputs({{96, 80}, atlas, 24, 0.8}, rng);
    bench::WarpInputs b = splat.randomInputs({{96, 80}, atlas, 24, 0.8}, rng);
    b.uv = b.uv.clone();
    const cv::Vec2f edges[] = {{1, 1}, {0, 0}, {1.5f, -0.5f}, {NAN, 0.3f}, {0.4f, NAN}};
    for (size_t k = 0; k < std::size(edges); ++k) {
      b.uv.part.at<uint8_t>(3, 5 + static_cast<int>(k)) = 2;
      b.uv.uv.at<cv::Vec2f>(3, 5 + static_cast<int>(k)) = edges[k];
    }
    const TexelPixelPositions prev = texelPixelPositions(a.uv, atlas), cur = texelPixelPositions(b.uv, atlas);
    // The texels' motion over the whole atlas, every texel weighing fully, gathered by the kernel.
    cv::Mat motion(atlas.size(), CV_32FC4);
    for (int y = 0; y < motion.rows; ++y)
      for (int x = 0; x < motion.cols; ++x) {
        const cv::Vec4f c = cur.positions.at<cv::Vec4f>(y, x), p = prev.positions.at<cv::Vec4f>(y, x);
        motion.at<cv::Vec4f>(y, x) = {c[0] - p[0], c[1] - p[1], 0, 1};
      }
    WarpKernels warp(testDevice());
    const cv::Mat gathered = warp.gather(b.uv, motion, atlas, Sampling::Bilinear);
    const cv::Mat v = pixelMotion(prev, cur, b.uv, atlas);
    // The same bits on a CPU device; a GPU may round the kernel's division by 2.5 ulp.
    const bool cpu = testDevice().info().type == "cpu";
    size_t differ = 0;
    for (int y = 0; y < v.rows; ++y)
      for (int x = 0; x < v.cols; ++x) {
        const cv::Vec4f g = gathered.at<cv::Vec4f>(y, x);
        const cv::Vec2f h = v.at<cv::Vec2f>(y, x);
        const bool equal = cpu ? std::memcmp(&g[0], &h[0], 2 * sizeof(float)) == 0
                               : std::abs(g[0] - h[0]) + std::abs(g[1] - h[1]) <= 1e-4f;
        differ += !equal;
      }
    INFO("tile " << atlas.tile);
    CHECK(differ == 0);
    CHECK(cv::countNonZero(b.uv.part) > 1000);
  }
  UvMap beyond(8, 8);
  beyond.part.at<uint8_t>(2, 2) = 25;  // a part the atlas has no tile for
  const TexelPixelPositions none = texelPixelPositions(UvMap(8, 8), AtlasLayout::densePose(8));
  CHECK_THROWS_WITH(pixelMotion(none, none, beyond, AtlasLayout::densePose(8)), Catch::Contains("only 24 tiles"));
}
