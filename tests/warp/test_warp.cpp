// Warp kernels (kernels/warp.cl) against their C++ reference and against cv::remap, through
// the family's descriptor (host/bench/warp_routine.hpp).
#include <catch2/catch.hpp>

#include <cstring>

#include <opencv2/imgproc.hpp>

#include "host/bench/warp_routine.hpp"
#include "host/warp/warp.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;
using bench::RandomWarpSpec;
using bench::WarpDirection;
using bench::WarpInputs;
using bench::WarpRoutine;

namespace {
bool sameBits(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

const WarpRoutine kGather{WarpDirection::Gather, Sampling::Bilinear, {}};
const WarpRoutine kSplat{WarpDirection::Splat, Sampling::Bilinear, {}};

// Every variant of one direction against the reference, on the same inputs.
void checkAgainstReference(WarpKernels& warp, WarpDirection direction, const WarpInputs& in,
                           const Background& bg = {}) {
  for (WarpRoutine routine : WarpRoutine::all()) {
    if (routine.direction != direction) continue;
    routine.background = bg;
    INFO(routine.name() << ", sampling " << static_cast<int>(routine.sampling));
    CHECK(maxAbsDiff(routine.run(warp, in), routine.reference(in)) <= routine.tolerance());
  }
}
}  // namespace

TEST_CASE("gather matches the C++ reference in every sampling mode", "[warp]") {
  std::mt19937 rng(1);
  WarpKernels warp(testDevice());
  // Some holes, so the coverage-aware bilinear path is exercised.
  const WarpInputs in = kGather.randomInputs({{61, 47}, AtlasLayout::densePose(16), 24, 0.8, 0, 300}, rng);
  const cv::Mat bgImage = randomImage(in.uv.size(), rng);
  for (const Background& bg : {Background{nullptr, cv::Scalar(1, 0.5, 0, 1)}, Background{&bgImage, {}}})
    checkAgainstReference(warp, WarpDirection::Gather, in, bg);
}

TEST_CASE("bilinear gather matches a per-tile cv::remap within 1e-4", "[warp]") {
  std::mt19937 rng(2);
  WarpKernels warp(testDevice());
  const AtlasLayout atlas = AtlasLayout::densePose(24);
  // cv::remap snaps coordinates to 1/32 of a pixel (INTER_BITS = 5): UVs on that grid make the
  // two definitions the same function, so any difference is a bug, not rounding.
  const WarpInputs in = kGather.randomInputs({{80, 64}, atlas, 24, 0.9, 1.0f / (32 * (atlas.tile - 1))}, rng);
  const UvMap& uv = in.uv;
  const cv::Mat got = kGather.run(warp, in);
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
    cv::remap(in.texture(atlas.tileRect(p)).clone(), remapped, mapX, mapY, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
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
  checkAgainstReference(warp, WarpDirection::Splat,
                        kSplat.randomInputs({{96, 80}, AtlasLayout::densePose(16), 24, 0.7}, rng));
}

TEST_CASE("the host's sparse splat gives the kernel's bits", "[warp]") {
  std::mt19937 rng(31);
  WarpKernels warp(testDevice());
  // The same bits on a CPU device; a GPU may round the kernel's division differently (OpenCL
  // allows 2.5 ulp without -cl-fp32-correctly-rounded-divide-sqrt).
  const bool cpu = testDevice().info().type == "cpu";
  auto same = [&](const cv::Mat& host, const cv::Mat& device) {
    return cpu ? sameBits(host, device)
               : maxAbsDiff(host, device) <= 1e-5 * std::max(1.0, cv::norm(device, cv::NORM_INF));
  };
  // Many pixels per texel (colours in [0, 1]), then pixel coordinates as colours (T-diff's texel
  // positions: sums far above 1, the fixed point's high word in use), on a single chart and on
  // one-texel tiles too; UVs on and beyond the tile's edges and NaN among them.
  for (const RandomWarpSpec& spec : {RandomWarpSpec{{96, 80}, AtlasLayout::densePose(16), 24, 0.7},
                                     RandomWarpSpec{{120, 90}, AtlasLayout::densePose(40), 5, 0.9},
                                     RandomWarpSpec{{40, 40}, AtlasLayout::singleChart(32), 1, 1.0},
                                     RandomWarpSpec{{30, 20}, AtlasLayout::densePose(1), 24, 0.8}}) {
    WarpInputs in = kSplat.randomInputs(spec, rng);
    in.uv = in.uv.clone();
    const cv::Vec2f edges[] = {{1, 1}, {0, 0}, {1.5f, -0.5f}, {-2, 3}, {NAN, 0.3f}, {0.4f, NAN}, {1, 0}};
    for (size_t k = 0; k < std::size(edges); ++k) {
      const int y = static_cast<int>(k) % in.uv.height(), x = (7 * static_cast<int>(k)) % in.uv.width();
      in.uv.part.at<uint8_t>(y, x) = 1;
      in.uv.uv.at<cv::Vec2f>(y, x) = edges[k];
    }
    INFO("frame " << spec.frame.width << "x" << spec.frame.height << ", tile " << spec.atlas.tile);
    CHECK(same(splatSparse(in.image, in.uv, in.atlas), kSplat.run(warp, in)));
    for (int y = 0; y < in.image.rows; ++y)
      for (int x = 0; x < in.image.cols; ++x) in.image.at<cv::Vec4f>(y, x) = {float(x), float(y), 0, 1};
    CHECK(same(splatSparse(in.image, in.uv, in.atlas), kSplat.run(warp, in)));
  }
}

TEST_CASE("splat on a single chart and with one pixel per texel", "[warp]") {
  std::mt19937 rng(4);
  WarpKernels warp(testDevice());
  WarpInputs in = kSplat.randomInputs({{40, 40}, AtlasLayout::singleChart(32), 1, 1.0}, rng);
  CHECK(maxAbsDiff(kSplat.run(warp, in), kSplat.reference(in)) <= kSplat.tolerance());
  in.uv = in.uv.clone();
  in.uv.part.at<uint8_t>(3, 3) = 2;  // a part the single chart does not have
  CHECK_THROWS_WITH(kSplat.run(warp, in), Catch::Contains("only 1 tiles"));
}

TEST_CASE("a bijective map round-trips through splat and gather within 0.5/255", "[warp]") {
  // 4 parts of 32 x 32 pixels, each pixel on its own texel centre of a 32-texel tile.
  const int n = 32;
  WarpInputs in{AtlasLayout::densePose(n), UvMap(2 * n, 2 * n), cv::Mat(), cv::Mat()};
  for (int y = 0; y < 2 * n; ++y)
    for (int x = 0; x < 2 * n; ++x) {
      in.uv.part.at<uint8_t>(y, x) = static_cast<uint8_t>(1 + (y / n) + 2 * (x / n));
      in.uv.uv.at<cv::Vec2f>(y, x) = cv::Vec2f((x % n) / float(n - 1), 1.0f - (y % n) / float(n - 1));
    }
  std::mt19937 rng(5);
  in.image = randomImage(in.uv.size(), rng);
  WarpKernels warp(testDevice());
  // Not Truncate: int(x / 31 * 31) can land one texel low, so --compat is not a bijection.
  for (Sampling s : {Sampling::Bilinear, Sampling::Nearest}) {
    in.texture = WarpRoutine{WarpDirection::Splat, s, {}}.run(warp, in);
    const cv::Mat back = WarpRoutine{WarpDirection::Gather, s, {}}.run(warp, in);
    INFO("sampling " << static_cast<int>(s));
    CHECK(maxAbsDiff(back, in.image) <= 0.5 / 255);
  }
}

TEST_CASE("warps are deterministic: the same bits on every run and on each device", "[warp]") {
  std::mt19937 rng(6);
  // Many pixels onto few texels: thousands of atomic additions race on each texel.
  WarpInputs in = kSplat.randomInputs({{200, 150}, AtlasLayout::densePose(20), 3, 1.0}, rng);
  const WarpRoutine compat{WarpDirection::Splat, Sampling::Truncate, {}};
  WarpKernels first(testDevice(0));
  const cv::Mat a = kSplat.run(first, in);
  for (int run = 0; run < 3; ++run) CHECK(sameBits(kSplat.run(first, in), a));
  WarpKernels second(testDevice(1));
  CHECK(sameBits(kSplat.run(second, in), a));
  in.texture = a;
  CHECK(sameBits(kGather.run(second, in), kGather.run(first, in)));
  CHECK(sameBits(compat.run(second, in), compat.run(first, in)));
}
