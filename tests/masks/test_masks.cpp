// Person masks for ordinary video (host/masks): the clip's background model, the per-frame cut,
// --background auto/estimate, `tuv masks`, and mattes from other tools through --masks.
#include <catch2/catch.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "host/core/files.hpp"
#include "host/io/frames.hpp"
#include "host/io/iuv_io.hpp"
#include "host/masks/background_model.hpp"
#include "host/masks/clip_masks.hpp"
#include "host/masks/person_mask.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {

double iou(const cv::Mat& a, const cv::Mat& b) {
  const double uni = cv::countNonZero(a | b);
  return uni == 0 ? 1 : cv::countNonZero(a & b) / uni;
}

// Smooth random colours, each channel within [lo, hi].
cv::Mat texture(cv::Size size, cv::Scalar lo, cv::Scalar hi, uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat noise(size, CV_32FC3);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 1);
  cv::GaussianBlur(noise, noise, {0, 0}, 2);
  cv::normalize(noise, noise, 0, 1, cv::NORM_MINMAX);
  cv::Mat out(size, CV_8UC3);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      for (int c = 0; c < 3; ++c)
        out.at<cv::Vec3b>(y, x)[c] = cv::saturate_cast<uint8_t>(lo[c] + (hi[c] - lo[c]) * noise.at<cv::Vec3f>(y, x)[c]);
  return out;
}

// The still, green, textured scene the tests' people stand in (size x size).
cv::Mat greenScene(int size) { return texture({size, size}, {40, 100, 30}, {120, 200, 100}, 1); }

// A person walking across a still, textured scene in a skirt that DensePose does not see: the
// raw IUV covers the body only, the true mask is body + skirt. Frame `empty` has nobody in it.
struct Scene {
  std::vector<cv::Mat> frames, truth;
  std::vector<UvMap> iuv;
};

Scene walkingPerson(int count, int size, int empty = -1) {
  Scene scene;
  const cv::Mat background = greenScene(size);
  const cv::Mat clothes = texture({size, size}, {60, 20, 150}, {160, 90, 250}, 2);
  for (int t = 0; t < count; ++t) {
    cv::Mat body = cv::Mat::zeros(size, size, CV_8UC1), person = body.clone();
    if (t != empty) {
      const cv::Point centre(static_cast<int>(size * (0.3 + 0.4 * t / (count - 1.0))), size / 2);
      cv::ellipse(body, centre, {size * 8 / 100, size * 30 / 100}, 0, 0, 360, 255, cv::FILLED);
      person = body.clone();
      cv::ellipse(person, centre + cv::Point(0, size * 12 / 100), {size * 16 / 100, size * 12 / 100}, 0, 0, 360, 255,
                  cv::FILLED);
    }
    // A soft edge, as a camera gives: the mix half way is the boundary.
    cv::Mat alpha;
    person.convertTo(alpha, CV_32F, 1 / 255.0);
    cv::GaussianBlur(alpha, alpha, {3, 3}, 0);
    cv::Mat frame(size, size, CV_8UC3);
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        const float a = alpha.at<float>(y, x);
        frame.at<cv::Vec3b>(y, x) =
            cv::Vec3b(cv::Vec3f(clothes.at<cv::Vec3b>(y, x)) * a + cv::Vec3f(background.at<cv::Vec3b>(y, x)) * (1 - a));
      }
    UvMap iuv(size, size);
    iuv.part.setTo(2, body);
    iuv.uv.setTo(cv::Scalar(0.5, 0.5), body);
    scene.frames.push_back(frame);
    scene.truth.push_back(person);
    scene.iuv.push_back(iuv);
  }
  return scene;
}

// `tuv masks` on a folder laid out as writeScene writes it, into DIR/out unless `out` says.
CommandResult runMasks(const fs::path& dir, const std::string& flags = "", const std::string& out = "out") {
  return runTuv("masks --frames " + (dir / "frames").string() + " --iuv " + (dir / "iuv").string() + " " + flags +
                " --out " + (dir / out).string());
}

fs::path writeScene(const Scene& scene, const fs::path& dir) {
  fs::create_directories(dir / "frames");
  fs::create_directories(dir / "iuv");
  for (size_t t = 0; t < scene.frames.size(); ++t) {
    cv::imwrite((dir / "frames" / ("frame" + std::to_string(t) + ".png")).string(), scene.frames[t]);
    writeIuvNpy(dir / "iuv" / ("frame" + std::to_string(t) + ".npy"), scene.iuv[t]);
  }
  return dir;
}

}  // namespace

TEST_CASE("the background model finds what a pixel shows while the person is away, not its median", "[masks]") {
  // One pixel over 30 frames: 22 with the person's changing colours beside it (its support two
  // pixels away; a colour held for three frames, as a still garment does), 8 with the background
  // (the support four pixels away, the model's full clearance).
  const cv::Vec3b background(100, 150, 200);
  std::vector<cv::Mat> frames, supports;
  for (int t = 0; t < 30; ++t) {
    const bool clear = t % 4 == 0 && t < 32;
    cv::Mat support = cv::Mat::zeros(1, 9, CV_8UC1);
    support.at<uint8_t>(0, clear ? 0 : 2) = 255;
    const uint8_t v = static_cast<uint8_t>(20 + 7 * (t / 3));
    const cv::Vec3b colour = clear ? cv::Vec3b(101 + t % 3, 149, 199) : cv::Vec3b(v, 255 - v, v / 2);
    frames.push_back(cv::Mat(1, 9, CV_8UC3, cv::Scalar(colour[0], colour[1], colour[2])));
    supports.push_back(support);
  }
  BackgroundModelOptions options;
  options.clearance = 4;
  const BackgroundModel model = buildBackgroundModel(frames, supports, options);
  const cv::Vec3f found = model.colour.at<cv::Vec3f>(0, 4);
  INFO("found " << found << " with weight " << model.weight.at<float>(0, 4));
  CHECK(cv::norm(found - cv::Vec3f(background)) < 3);
  CHECK(model.weight.at<float>(0, 4) == Approx(8).margin(0.01));
  // The pixel under the support in frames where the person is there, 2 px from it elsewhere.
  CHECK(model.weight.at<float>(0, 2) == Approx(8 * 0.5).margin(0.01));
  CHECK(clearanceWeight(cv::Mat::zeros(3, 3, CV_8UC1), 4).at<float>(1, 1) == 1);  // nobody: all background
}

TEST_CASE("the support past its spill band stays the person's and a frame the model disagrees with is cut without it",
          "[masks]") {
  // A garment of exactly the scene's colour, where the model knows the scene: colour says
  // background everywhere, but DensePose's spill is a thin band at the support's edge.
  const cv::Mat scene = greenScene(96);
  BackgroundModel model;
  scene.convertTo(model.colour, CV_32FC3);
  model.weight = cv::Mat(96, 96, CV_32F, cv::Scalar(10));
  model.agreement = 1;
  cv::Mat support = cv::Mat::zeros(96, 96, CV_8UC1);
  cv::ellipse(support, {48, 48}, {14, 36}, 0, 0, 360, 255, cv::FILLED);
  const cv::Mat mask = segmentPerson(scene, support, model, PersonMaskParams{});
  cv::Mat deep;
  cv::erode(support, deep, cv::getStructuringElement(cv::MORPH_ELLIPSE, {7, 7}));  // 3 px: past 2 % of 72 px
  CHECK(cv::countNonZero(deep & ~mask) == 0);
  CHECK(cv::countNonZero(mask & ~support) == 0);  // nothing of the scene taken
  CHECK(frameAgreement(model, scene, support, 8, 12) == 1);
  // A frame of another scene (a cut, a fade): the model says nothing about it.
  const cv::Mat other = texture({96, 96}, {0, 0, 0}, {255, 255, 255}, 7);
  CHECK(frameAgreement(model, other, support, 8, 12) < kStillAgreement);
  const cv::Mat without = segmentPerson(other, support, BackgroundModel{}, PersonMaskParams{});
  CHECK(cv::countNonZero(segmentPerson(other, support, model, PersonMaskParams{}) != without) == 0);
  CHECK(frameAgreement(model, other, cv::Mat(96, 96, CV_8UC1, cv::Scalar(255)), 8, 12) == 1);  // nothing clear
}

namespace {
// A still scene the model knows, a person's support, and a figure standing against the person's
// side that the model does not know (it reaches far past the person; small enough that the
// frame still agrees with the model). The person's clothes are a colour the scene lacks.
struct FigureBeside {
  static constexpr double kDark = 20;  // the figure's grey: neither the scene's nor the clothes'
  BackgroundModel model;
  cv::Mat support, figure, frame;
};

FigureBeside figureBeside(const cv::Mat& still) {
  FigureBeside s;
  still.convertTo(s.model.colour, CV_32FC3);
  s.model.weight = cv::Mat(still.size(), CV_32F, cv::Scalar(10));
  s.model.agreement = 1;
  s.support = cv::Mat::zeros(still.size(), CV_8UC1);
  s.figure = s.support.clone();
  cv::ellipse(s.support, {50, 64}, {10, 40}, 0, 0, 360, 255, cv::FILLED);
  cv::rectangle(s.figure, cv::Rect(58, 30, 22, 60), 255, cv::FILLED);
  s.figure &= ~s.support;
  s.frame = still.clone();
  s.frame.setTo(cv::Scalar(230, 60, 200), s.support);
  s.frame.setTo(cv::Scalar::all(FigureBeside::kDark), s.figure);
  return s;
}

void checkFigureLeftToTheScene(const FigureBeside& s) {
  const cv::Mat mask = segmentPerson(s.frame, s.support, s.model, PersonMaskParams{});
  INFO("figure pixels taken: " << cv::countNonZero(mask & s.figure) << " of " << cv::countNonZero(s.figure));
  CHECK(cv::countNonZero(mask & s.figure) < 0.05 * cv::countNonZero(s.figure));
  CHECK(iou(mask, s.support) >= 0.9);
}
}  // namespace

TEST_CASE("a figure moving in the scene beside the person is not taken for the person", "[masks]") {
  // The figure differs from the model, as the person does: the colours decide there, and the
  // figure's (dark) is never the person's.
  checkFigureLeftToTheScene(figureBeside(greenScene(128)));
}

TEST_CASE("a moving scene that differs from the model is no evidence for the person", "[masks]") {
  // The figure's dark colour is one the person wears a little (a belt) and the scene shows more
  // often (a still dark stripe the model knows): the colours say "background", weakly.
  // Differing from the model must not outweigh them, as a scene that moves differs from any one
  // view of it (with the model's judgement held up to 0.95 there, 781 of the figure's 1,200
  // pixels were taken).
  const cv::Scalar dark = cv::Scalar::all(FigureBeside::kDark);
  cv::Mat still = greenScene(128);
  cv::rectangle(still, cv::Rect(27, 40, 8, 54), dark, cv::FILLED);  // the stripe, left of the person
  FigureBeside s = figureBeside(still);
  cv::Mat belt = cv::Mat::zeros(still.size(), CV_8UC1);
  cv::rectangle(belt, cv::Rect(40, 60, 21, 5), 255, cv::FILLED);
  s.frame.setTo(dark, belt & s.support);
  checkFigureLeftToTheScene(s);
}

TEST_CASE("estimated masks take the skirt DensePose misses and leave the scene", "[masks]") {
  const Scene scene = walkingPerson(20, 96, 10);
  const fs::path dir = writeScene(scene, freshDir("masks_estimate"));
  MaskOptions options;
  CHECK(maskSource(scene.frames[0], options) == "estimate");  // no alpha, no backdrop
  const MaskOptions estimated = withClipMasks(options, FrameSequence::open(dir / "frames"), dir / "iuv", true);
  REQUIRE(estimated.clip);
  for (size_t t = 0; t < scene.frames.size(); ++t) {
    const std::string name = "frame" + std::to_string(t);
    const cv::Mat mask = computeMask(scene.frames[t], name, name, estimated);
    if (t == 10) {  // nobody in the picture: an empty mask
      CHECK(cv::countNonZero(mask) == 0);
      continue;
    }
    const double estimate = iou(mask, scene.truth[t]), support = iou(scene.iuv[t].part > 0, scene.truth[t]);
    INFO(name << ": IoU " << estimate << ", the support's " << support);
    CHECK(estimate >= 0.9);
    CHECK(support < 0.8);
  }
  // What the stages would do without the estimate: the whole frame, only when asked for.
  options.background = "none";
  CHECK(cv::countNonZero(computeMask(scene.frames[0], "frame0", "frame0", options)) == 96 * 96);
  CHECK(withClipMasks(options, FrameSequence::open(dir / "frames"), dir / "iuv", true).clip == nullptr);
}

TEST_CASE("auto masks: alpha, then a backdrop, then the estimate", "[masks]") {
  cv::Mat white(32, 32, CV_8UC3, cv::Scalar::all(255));
  cv::circle(white, {16, 16}, 6, cv::Scalar(20, 40, 200), cv::FILLED);
  CHECK(maskSource(white, MaskOptions{}) == "white");
  cv::Mat rgba;
  cv::cvtColor(white, rgba, cv::COLOR_BGR2BGRA);
  rgba.at<cv::Vec4b>(0, 0)[3] = 0;
  CHECK(maskSource(rgba, MaskOptions{}) == "alpha");
  const cv::Mat scene = texture({32, 32}, {0, 0, 0}, {255, 255, 255}, 3);
  CHECK(maskSource(scene, MaskOptions{}) == "estimate");
  MaskOptions folder;
  folder.folder = "somewhere";
  CHECK(maskSource(scene, folder) == "folder");
  // An estimated mask asked for without the clip's masks is a bug in the caller, not input.
  CHECK_THROWS_AS(computeMask(scene, "f", "f.png", MaskOptions{}), std::logic_error);
}

TEST_CASE("mattes from other tools through --masks: nonzero is the person", "[masks][io]") {
  const fs::path dir = freshDir("masks_mattes");
  cv::Mat matte(8, 8, CV_8UC1, cv::Scalar(0));
  matte.at<uint8_t>(1, 1) = 1;   // detectron2's instance masks saved as PNG: 0 / 1
  matte.at<uint8_t>(2, 2) = 37;  // a soft matte's faint edge
  matte.at<uint8_t>(3, 3) = 255;
  cv::imwrite((dir / "a.png").string(), matte);
  cv::Mat rgba(8, 8, CV_8UC4, cv::Scalar(0, 0, 0, 0));
  rgba.at<cv::Vec4b>(4, 4) = cv::Vec4b(9, 9, 9, 255);
  cv::imwrite((dir / "b.png").string(), rgba);
  MaskOptions options;
  options.folder = dir;
  const cv::Mat frame(8, 8, CV_8UC3, cv::Scalar::all(128));
  const cv::Mat a = computeMask(frame, "a", "a", options);
  CHECK(cv::countNonZero(a) == 3);
  CHECK(a.at<uint8_t>(1, 1) == 255);
  CHECK(a.at<uint8_t>(2, 2) == 255);
  CHECK(cv::countNonZero(computeMask(frame, "b", "b", options)) == 1);
}

TEST_CASE("tuv masks: PNGs and a contact sheet, a warning for an empty frame, one-line errors", "[masks][cli]") {
  const fs::path dir = writeScene(walkingPerson(12, 96, 5), freshDir("masks_cli"));
  const CommandResult r = runMasks(dir);
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  CHECK_THAT(r.output, Catch::Contains("12 frame(s) from estimate") &&
                           Catch::Contains("frame5 has no DensePose support") && Catch::Contains("empty mask"));
  for (int t = 0; t < 12; ++t) CHECK(fs::exists(dir / "out" / ("frame" + std::to_string(t) + ".png")));
  const cv::Mat sheet = cv::imread((dir / "out" / "contact_sheet.png").string());
  CHECK(sheet.cols == 10 * 160);
  CHECK(cv::countNonZero(cv::imread((dir / "out" / "frame5.png").string(), cv::IMREAD_GRAYSCALE)) == 0);

  const CommandResult none = runMasks(dir, "--background none", "none");
  CHECK(none.exitCode == 0);
  CHECK_THAT(none.output, Catch::Contains("from none, covering 100.0 %"));

  for (const std::string& bad : {"--mask-threshold nan", "--mask-reach -1", "--mask-smoothness inf"}) {
    const CommandResult b = runMasks(dir, bad, "bad");
    INFO(bad << ": " << b.output);
    CHECK(b.exitCode == 2);
    CHECK_THAT(b.output, Catch::Contains(bad.substr(0, bad.find(' '))));
    CHECK(std::count(b.output.begin(), b.output.end(), '\n') == 1);
  }
  fs::remove(dir / "iuv" / "frame3.npy");
  const CommandResult missing = runMasks(dir, "", "partial");
  CHECK(missing.exitCode == 1);
  CHECK_THAT(missing.output, Catch::Contains("no IUV for frame frame3"));
  CHECK_FALSE(fs::exists(dir / "partial"));
  CHECK(!fs::exists(dir / "bad"));
}

TEST_CASE("auto masks are decided once for the clip: a video fading in from black is estimated throughout",
          "[masks][cli]") {
  // Megamind.avi's first frames are black at the border: they keyed on black, and the next
  // frame, estimated, found no clip masks made ("estimated masks were not made", exit 1).
  Scene scene = walkingPerson(12, 96);
  scene.frames[0] = cv::Mat::zeros(96, 96, CV_8UC3);
  scene.frames[1] *= 0.05;
  const fs::path dir = writeScene(scene, freshDir("masks_fade_in"));
  CHECK(maskSource(scene.frames[0], MaskOptions{}) == "black");
  const FrameSequence frames = FrameSequence::open(dir / "frames");
  CHECK(clipMaskSource(frames, MaskOptions{}) == "estimate");
  MaskOptions white;
  white.background = "white";
  CHECK(clipMaskSource(frames, white) == "white");  // what the user asked for, as it is
  const CommandResult r = runMasks(dir);
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  CHECK_THAT(r.output, Catch::Contains("12 frame(s) from estimate"));
  const cv::Mat last = cv::imread((dir / "out" / "frame11.png").string(), cv::IMREAD_GRAYSCALE);
  CHECK(iou(last > 0, scene.truth[11]) >= 0.9);
}

TEST_CASE("a cut that drops much of the support falls back to the support and says so", "[masks][cli]") {
  // DensePose sees a thin figure whose colours are the scene's, where the model knows the scene:
  // the cut hands the whole support to the background. The support is kept, with a warning.
  Scene scene;
  const cv::Mat background = greenScene(96);
  for (int t = 0; t < 12; ++t) {
    UvMap iuv(96, 96);
    iuv.part(cv::Rect(10 + 6 * t, 20, 2, 60)).setTo(2);
    scene.frames.push_back(background.clone());
    scene.iuv.push_back(iuv);
  }
  const fs::path dir = writeScene(scene, freshDir("masks_lost_support"));
  const CommandResult r = runMasks(dir);
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  CHECK_THAT(r.output, Catch::Contains("frame5 dropped 100 % of the DensePose support") &&
                           Catch::Contains("the support is kept"));
  const cv::Mat mask = cv::imread((dir / "out" / "frame5.png").string(), cv::IMREAD_GRAYSCALE);
  CHECK(cv::countNonZero((mask > 0) != (scene.iuv[5].part > 0)) == 0);
}

TEST_CASE("tuv masks: frames of two shapes give their masks and one contact sheet", "[masks][cli]") {
  // Issue 39, 9: the contact sheet's panels of other heights ended the run in an OpenCV assertion,
  // after the masks were written.
  const fs::path dir = freshDir("masks_mixed");
  fs::create_directories(dir / "frames");
  fs::create_directories(dir / "iuv");
  for (const auto& [name, size] : {std::pair{"frame0", cv::Size(64, 40)}, std::pair{"frame1", cv::Size(40, 64)}}) {
    cv::Mat frame(size, CV_8UC4, cv::Scalar(0, 0, 0, 0));
    cv::circle(frame, {size.width / 2, size.height / 2}, 12, cv::Scalar(40, 80, 120, 255), cv::FILLED);
    cv::imwrite((dir / "frames" / (std::string(name) + ".png")).string(), frame);
    UvMap iuv(size.width, size.height);
    cv::circle(iuv.part, {size.width / 2, size.height / 2}, 10, cv::Scalar(2), cv::FILLED);
    writeIuvNpy(dir / "iuv" / (std::string(name) + ".npy"), iuv);
  }
  const CommandResult r = runMasks(dir);
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  CHECK(cv::imread((dir / "out" / "frame1.png").string(), cv::IMREAD_GRAYSCALE).size() == cv::Size(40, 64));
  CHECK_FALSE(cv::imread((dir / "out" / "contact_sheet.png").string()).empty());
}

TEST_CASE("tuv masks: all-black frames with empty IUVs get the empty-frame warning too", "[masks][cli]") {
  // Issue 39, 9: their masks come from the black backdrop, not the estimate, which alone warned.
  const fs::path dir = freshDir("masks_black");
  fs::create_directories(dir / "frames");
  fs::create_directories(dir / "iuv");
  for (int t = 0; t < 3; ++t) {
    const std::string name = "frame" + std::to_string(t);
    cv::imwrite((dir / "frames" / (name + ".png")).string(), cv::Mat(48, 48, CV_8UC3, cv::Scalar::all(0)));
    writeIuvNpy(dir / "iuv" / (name + ".npy"), UvMap(48, 48));
  }
  const CommandResult r = runMasks(dir);
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  CHECK_THAT(r.output, Catch::Contains("from black") &&
                           Catch::Contains("warning: 3 frame(s) with an empty IUV (nobody in the picture?): frame0"));
}

TEST_CASE("tuv run: a frame the person has left goes through every stage as an empty map", "[masks][run]") {
  const fs::path dir = writeScene(walkingPerson(8, 96, 4), freshDir("masks_run_empty"));
  const CommandResult r = runTuv("run --frames " + (dir / "frames").string() + " --iuv " + (dir / "iuv").string() +
                                 " --set optimize.steps=10 --out " + (dir / "run").string());
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  CHECK_THAT(r.output, Catch::Contains("masks: 8 frames from estimate") &&
                           Catch::Contains("frame4 has no DensePose support") && Catch::Contains("| relocated |"));
  for (const char* stage : {"extend", "optimize", "relocate"}) {
    INFO(stage);
    CHECK(readIuvNpy(dir / "run" / stage / "frame4.npy").validCount() == 0);
    CHECK(readIuvNpy(dir / "run" / stage / "frame3.npy").validCount() > 500);
  }
  CHECK_THAT(r.output, Catch::Contains("| relocated | 100.0 % |"));  // coverage: the empty frame does not count
}
