// Conformance with the official code on its own sample (../shared/data/temporaluv-sample):
// in --compat mode, texture extraction then rendering must give img_recovered.png exactly.
#include <catch2/catch.hpp>

#include <cstdio>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "host/io/frames.hpp"
#include "host/io/iuv_io.hpp"
#include "host/metrics/metrics.hpp"
#include "host/warp/warp.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
struct Rebuilt {
  cv::Mat image;  // 8-bit BGR
  cv::Mat mask;
};

Rebuilt rebuild(const fs::path& frameFile, const fs::path& iuvFile, Sampling s) {
  const cv::Mat frame8 = cv::imread(frameFile.string(), cv::IMREAD_UNCHANGED);
  const cv::Mat mask = computeMask(frame8, "img", frameFile.string(), MaskOptions{});
  UvMap uv = readIuv(iuvFile);
  // The official code keeps UVs outside the alpha mask (they splat background colour into the
  // texture); --compat does the same, the default drops them.
  if (s != Sampling::Truncate) uv.keepInside(mask);
  const cv::Mat image = toFloat4(frame8);
  WarpKernels warp(testDevice());
  const AtlasLayout atlas = AtlasLayout::densePose(200);
  const cv::Mat texture = warp.splat(image, uv, atlas, s);
  // The official renders are black wherever there is no UV (not the frame's colours: where
  // IUV_raw.png has no UV, img.png holds 10,850 non-black pixels that img_recovered.png has black).
  return {toBgr8(warp.gather(uv, texture, atlas, s, Background{nullptr, cv::Scalar(0, 0, 0, 1)})), mask};
}
}  // namespace

TEST_CASE("compat mode reproduces the official img_recovered.png exactly", "[conformance][data]") {
  TUV_REQUIRE_DATA(data);
  const fs::path sample = data / "temporaluv-sample";
  const fs::path img = sample / "setup_densepose" / "img.png";
  for (const char* stage : {"setup_densepose/IUV_raw.png", "extrapolation/IUV_extrapolation.png"}) {
    const fs::path iuv = sample / stage;
    const fs::path expected = iuv.parent_path() / "img_recovered.png";
    const Rebuilt r = rebuild(img, iuv, Sampling::Truncate);
    const cv::Mat want = cv::imread(expected.string(), cv::IMREAD_COLOR);
    cv::Mat diff;
    cv::absdiff(r.image, want, diff);
    cv::Mat differs;
    cv::transform(diff, differs, cv::Matx13f(1, 1, 1));
    const int mismatched = cv::countNonZero(differs);
    INFO(stage << ": " << mismatched << " of " << want.total() << " pixels differ");
    CHECK(mismatched == 0);
  }
}

TEST_CASE("default bilinear mode on the official sample (figure for the notes)", "[conformance][data]") {
  TUV_REQUIRE_DATA(data);
  const fs::path sample = data / "temporaluv-sample";
  const fs::path img = sample / "setup_densepose" / "img.png";
  const cv::Mat frame8 = cv::imread(img.string(), cv::IMREAD_UNCHANGED);
  cv::Mat frame;
  cv::cvtColor(frame8, frame, cv::COLOR_BGRA2BGR);
  for (const char* stage : {"setup_densepose/IUV_raw.png", "extrapolation/IUV_extrapolation.png"}) {
    const double compat = foregroundPsnr(rebuild(img, sample / stage, Sampling::Truncate).image, frame,
                                         rebuild(img, sample / stage, Sampling::Truncate).mask);
    const Rebuilt bil = rebuild(img, sample / stage, Sampling::Bilinear);
    const double bilinear = foregroundPsnr(bil.image, frame, bil.mask);
    std::printf("%s: foreground PSNR compat %.2f dB, bilinear %.2f dB\n", stage, compat, bilinear);
    // The default mode averages the many pixels that share a texel instead of keeping the last
    // one, so it rebuilds the frame at least as well.
    CHECK(bilinear >= compat);
  }
}
