// The trivial temporal baseline (host/metrics/temporal_mean.hpp, `tuv smooth`): U, V averaged
// over the neighbouring frames where the part is the same, against values worked by hand; the
// command's outputs, resume and bad input.
#include <catch2/catch.hpp>

#include "host/core/files.hpp"
#include "host/io/frames.hpp"
#include "host/io/iuv_io.hpp"
#include "host/metrics/temporal_mean.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

namespace {
// A 2 x 1 map: pixel 0 of part `p0` at (u0, 0.5), pixel 1 of part 3 at (0.2 + shift, 0.8).
UvMap twoPixels(uint8_t p0, float u0, float shift) {
  UvMap m(2, 1);
  m.part.at<uint8_t>(0, 0) = p0;
  m.uv.at<cv::Vec2f>(0, 0) = p0 ? cv::Vec2f(u0, 0.5f) : cv::Vec2f(0, 0);
  m.part.at<uint8_t>(0, 1) = 3;
  m.uv.at<cv::Vec2f>(0, 1) = cv::Vec2f(0.2f + shift, 0.8f);
  return m;
}
}  // namespace

TEST_CASE("the temporal mean averages U, V over the frames whose part is frame t's, and keeps t's parts", "[metrics]") {
  // Pixel 0: part 1 in frames 0 and 2 (U 0.1, 0.3), part 2 in frame 1 (U 0.9), none in frame 3.
  const std::vector<UvMap> window = {twoPixels(1, 0.1f, 0.0f), twoPixels(2, 0.9f, 0.1f), twoPixels(1, 0.3f, 0.2f),
                                     twoPixels(0, 0, 0.3f)};
  const UvMap at2 = temporalMean(window, 2);
  CHECK(at2.part.at<uint8_t>(0, 0) == 1);
  CHECK(at2.uv.at<cv::Vec2f>(0, 0)[0] == Approx((0.1 + 0.3) / 2));  // frame 1's part 2 left out
  CHECK(at2.uv.at<cv::Vec2f>(0, 0)[1] == Approx(0.5));
  CHECK(at2.uv.at<cv::Vec2f>(0, 1)[0] == Approx(0.2 + (0.0 + 0.1 + 0.2 + 0.3) / 4));
  const UvMap at1 = temporalMean(window, 1);
  CHECK(at1.part.at<uint8_t>(0, 0) == 2);
  CHECK(at1.uv.at<cv::Vec2f>(0, 0)[0] == Approx(0.9));  // alone with its part
  const UvMap at3 = temporalMean(window, 3);
  CHECK(at3.part.at<uint8_t>(0, 0) == 0);  // no part stays empty
  CHECK(at3.uv.at<cv::Vec2f>(0, 0) == cv::Vec2f(0, 0));
  CHECK_THROWS(temporalMean({UvMap(2, 1), UvMap(3, 1)}, 0));
  CHECK_THROWS(temporalMean(window, 4));
}

TEST_CASE("tuv smooth: each frame from its clipped window, resumable, and bad input gets one line", "[metrics][cli]") {
  const fs::path dir = freshDir("smooth");
  makeOutputFolder(dir / "iuv");
  for (int t = 0; t < 5; ++t)
    writeIuvNpy(dir / "iuv" / ("frame" + std::to_string(t) + ".npy"), twoPixels(1, 0.1f * t, 0));
  const std::string args = "smooth --iuv " + (dir / "iuv").string() + " --radius 1 --out " + (dir / "out").string();
  const CommandResult r = runTuv(args);
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  CHECK_THAT(r.output, Catch::Contains("5 frame(s), 5 made"));
  // Frame 0's window is frames 0, 1 (clipped); frame 2's is 1..3.
  CHECK(readIuvNpy(dir / "out" / "frame0.npy").uv.at<cv::Vec2f>(0, 0)[0] == Approx(0.05));
  CHECK(readIuvNpy(dir / "out" / "frame2.npy").uv.at<cv::Vec2f>(0, 0)[0] == Approx(0.2));
  CHECK(readIuvNpy(dir / "out" / "frame4.npy").uv.at<cv::Vec2f>(0, 0)[0] == Approx(0.35));
  CHECK_THAT(runTuv(args).output, Catch::Contains("0 made, 5 already there"));

  for (const std::string& bad : {"--radius 0", "--radius nan", "--radius 1000"}) {
    const CommandResult b =
        runTuv("smooth --iuv " + (dir / "iuv").string() + " " + bad + " --out " + (dir / "bad").string());
    INFO(bad << ": " << b.output);
    CHECK(b.exitCode == 2);
    CHECK_THAT(b.output, Catch::Contains("--radius"));
    CHECK(std::count(b.output.begin(), b.output.end(), '\n') == 1);
  }
  makeOutputFolder(dir / "empty");
  const CommandResult none = runTuv("smooth --iuv " + (dir / "empty").string() + " --out " + (dir / "bad").string());
  CHECK(none.exitCode == 1);
  CHECK_THAT(none.output, Catch::Contains("holds no IUV files"));
  writeIuvNpy(dir / "iuv" / "frame5.npy", UvMap(3, 1));
  const CommandResult sizes = runTuv(args + "2");  // the frames before it are made (and kept for a rerun)
  CHECK(sizes.exitCode == 1);
  CHECK_THAT(sizes.output, Catch::Contains("frame5.npy: is not the size of frame3.npy"));
  CHECK_FALSE(fs::exists(dir / "bad"));
}

}  // namespace tuv::test
