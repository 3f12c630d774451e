// UV optimization on the device (kernels/uvopt.cl) against the C++ reference objective, through
// the family's descriptor (host/bench/uvopt_routine.hpp).
#include <catch2/catch.hpp>

#include <limits>
#include <opencv2/imgcodecs.hpp>
#include "host/bench/uvopt_routine.hpp"
#include "host/io/frames.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/metrics/metrics.hpp"
#include "host/optimize/objective.hpp"
#include "host/optimize/optimizer.hpp"
#include "host/synth/synth.hpp"
#include "host/warp/warp.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
using bench::UvOptInputs;
using bench::UvOptRoutine;

// The device's objective and gradient against the reference: each term, and the gradient.
void checkObjective(UvOptimizer& opt, const UvOptInputs& r, const ObjectiveWeights& w, bool allTerms) {
  cv::Mat refGrad, devGrad;
  const ObjectiveValue ref = UvOptRoutine::reference(r, w, &refGrad);
  const ObjectiveValue dev = UvOptRoutine::run(opt, r, w, &devGrad);
  const double err = cv::norm(devGrad, refGrad, cv::NORM_L2) / cv::norm(refGrad, cv::NORM_L2);
  INFO("weights " << w.image << "/" << w.alpha1 << "/" << w.alpha2 << ": L ref " << ref.total() << " device "
                  << dev.total() << ", gradient relative error " << err);
  const double eps = UvOptRoutine::kTermEpsilon, margin = UvOptRoutine::kTermMargin;
  CHECK(dev.image == Approx(ref.image).epsilon(eps).margin(margin));
  if (allTerms) {
    CHECK(dev.first == Approx(ref.first).epsilon(eps).margin(margin));
    CHECK(dev.second == Approx(ref.second).epsilon(eps).margin(margin));
  }
  CHECK(err <= UvOptRoutine::kGradientError);
}

// `steps` plain descent steps (rate 1e-4) on the device against the same steps of the C++
// reference, compared as moves from the same (float) starting point.
void checkDescentSteps(UvOptimizer& opt, const UvOptInputs& r, const ObjectiveWeights& w, int steps) {
  const double rate = 1e-4;
  const cv::Mat want = UvOptRoutine::descentMovesReference(r, w, steps, rate);
  const cv::Mat moved = UvOptRoutine::descentMoves(opt, r, w, steps, rate);
  CHECK(cv::norm(moved, want, cv::NORM_INF, r.problem.part) <= UvOptRoutine::kMoveError);
  CHECK(cv::norm(want, cv::NORM_INF, r.problem.part) > 1e-4);  // the steps are not trivially zero
}
}  // namespace

TEST_CASE("the device objective and gradient equal the C++ reference", "[optimize]") {
  UvOptimizer opt(testDevice());
  for (uint32_t seed : {4u, 5u}) {
    const UvOptInputs r = UvOptRoutine::randomInputs(seed);
    for (const ObjectiveWeights& w :
         {ObjectiveWeights{1, 0, 0}, ObjectiveWeights{0, 100, 10}, ObjectiveWeights{1, 100, 10}}) {
      INFO("seed " << seed);
      checkObjective(opt, r, w, true);
    }
  }
}

namespace {
// The device's objective and gradient against the reference at the problem's positions, then
// three descent steps (each step's bins must be rebuilt from the moved pixels).
void checkAgainstReference(UvOptimizer& opt, const UvOptInputs& r) {
  const ObjectiveWeights w{1, 100, 10};
  checkObjective(opt, r, w, false);
  checkDescentSteps(opt, r, w, 3);
}
}  // namespace

TEST_CASE("a frame covering little of the atlas (most bins empty) matches the reference too", "[optimize]") {
  // 24 x 18 pixels in 64-texel tiles (4 x 4 bins a tile): most bins have no pixel, and a bin
  // writes only the texels its pixels touch.
  UvOptimizer opt(testDevice());
  checkAgainstReference(opt, UvOptRoutine::randomInputs(9, 24, 18, 64));
}

TEST_CASE("many pixels a bin, footprints across bin edges: the reference again, and the same bits every run",
          "[optimize]") {
  // 64 x 48 pixels in 40-texel tiles (bins of 16, 16 and 8 texels): about 100 pixels a bin, and
  // one in eight footprints straddles two or four bins.
  UvOptimizer opt(testDevice());
  checkAgainstReference(opt, UvOptRoutine::randomInputs(10, 64, 48, 40));
  // The order of a bin's pixels varies with the atomics of the threads (on a larger frame, so
  // that they run at once); the sums must not.
  const UvOptInputs r = UvOptRoutine::randomInputs(11, 512, 384, 40);
  const ObjectiveWeights w{1, 100, 10};
  cv::Mat first, again;
  const ObjectiveValue a = UvOptRoutine::run(opt, r, w, &first);
  for (int k = 0; k < 5; ++k) {
    const ObjectiveValue b = UvOptRoutine::run(opt, r, w, &again);
    CHECK(b.total() == a.total());
    CHECK(cv::norm(first, again, cv::NORM_INF) == 0);
  }
}

TEST_CASE("one device descent step equals the reference step within 1e-5", "[optimize]") {
  UvOptimizer opt(testDevice());
  checkDescentSteps(opt, UvOptRoutine::randomInputs(6), ObjectiveWeights{1, 100, 10}, 1);
}

TEST_CASE("the device Adam update equals the reference update over three steps within 1e-5", "[optimize]") {
  UvOptimizer opt(testDevice());
  const UvOptInputs r = UvOptRoutine::randomInputs(7);
  const ObjectiveWeights w{1, 100, 10};
  const double rate = 0.05;
  const int tile = r.problem.atlas.tile;
  const std::vector<cv::Mat> device = UvOptRoutine::adamPositions(opt, r, w, 3, rate);
  cv::Mat m, v;
  for (int t = 1; t <= 3; ++t) {
    // The device's gradient where its step t started, then the reference update from there.
    UvOptInputs at = r;
    at.positions = device[t - 1];
    cv::Mat g;
    UvOptRoutine::run(opt, at, w, &g);
    const cv::Mat want = UvOptRoutine::adamStepReference(device[t - 1], g, r.problem.part, tile, t, rate, m, v);
    INFO("step " << t);
    CHECK(cv::norm(device[t], want, cv::NORM_INF, r.problem.part) <= UvOptRoutine::kMoveError);
    CHECK(cv::norm(device[t], device[t - 1], cv::NORM_INF, r.problem.part) > 0.01);  // it moved
  }
}

TEST_CASE("an Adam step's passes come back in order, each with its finished event", "[optimize]") {
  const UvOptInputs r = UvOptRoutine::randomInputs(8);
  const OptimizeParams params;
  UvOptimizer opt(testDevice());
  UvOptRoutine::load(opt, r, params);
  for (int t = 1; t <= 2; ++t) {
    std::vector<std::string> names;
    for (const auto& [name, event] : opt.enqueueStepPasses(params, t)) {
      names.push_back(name);
      event.wait();
      CHECK(event.getProfilingInfo<CL_PROFILING_COMMAND_END>() >= event.getProfilingInfo<CL_PROFILING_COMMAND_START>());
    }
    CHECK(names == UvOptimizer::adamStepKernels());
  }
}

TEST_CASE("official sample: the loss falls monotonically at the default settings and PSNR rises", "[optimize][data]") {
  TUV_REQUIRE_DATA(data);
  const fs::path s = data / "temporaluv-sample";
  const cv::Mat img8 = readImage(s / "setup_densepose" / "img.png");
  MaskOptions alpha;
  alpha.background = "alpha";
  const cv::Mat mask = computeMask(img8, "img", "", alpha);
  UvMap uv = readIuv(s / "extrapolation" / "IUV_extrapolation.png");
  uv.keepInside(mask);
  const AtlasLayout atlas = AtlasLayout::densePose(200);
  UvOptimizer opt(testDevice());
  OptimizeParams params;
  params.steps = 40;
  params.lossEvery = 5;
  std::vector<LossRecord> curve;
  const cv::Mat image = toFloat4(img8);
  const UvMap out = opt.optimize(image, uv, atlas, params, &curve);
  for (size_t i = 1; i < curve.size(); ++i) {
    INFO("step " << curve[i].step << ": " << curve[i].value.total() << " after " << curve[i - 1].value.total());
    CHECK(curve[i].value.total() < curve[i - 1].value.total());
  }
  auto rebuild = [&](const UvMap& m) {
    WarpKernels warp(testDevice());
    const cv::Mat t = warp.splat(image, m, atlas, Sampling::Bilinear);
    return foregroundPsnr(
        toBgr8(warp.gather(m, t, atlas, Sampling::Bilinear, Background{nullptr, cv::Scalar(0, 0, 0, 1)})),
        toBgr8(image), mask);
  };
  const double before = rebuild(uv), after = rebuild(out);
  std::printf("official sample, 40 default steps from IUV_extrapolation.png: %.2f -> %.2f dB\n", before, after);
  CHECK(after > before + 3);
}

TEST_CASE("tuv optimize: two devices give the same bytes as one, and a rerun skips done frames",
          "[optimize][scheduler]") {
  const fs::path dir = freshDir("optimize_devices");
  makeSynth(dir / "seq", 6, 96, 32);
  const std::string args = "optimize --frames " + (dir / "seq" / "frames").string() + " --iuv " +
                           (dir / "seq" / "gt" / "iuv").string() + " --tile 32 --steps 20";
  CommandResult one = runTuv(args + " --devices 0 --out " + (dir / "one").string());
  CommandResult two = runTuv(args + " --devices all --out " + (dir / "two").string());
  INFO(one.output << two.output);
  REQUIRE(one.exitCode == 0);
  REQUIRE(two.exitCode == 0);
  CHECK_THAT(two.output, Catch::Contains("on 2 device(s)") || Catch::Contains("on 1 device(s)"));
  for (int t = 0; t < 6; ++t) {
    const std::string name = "frame" + std::to_string(t);
    CHECK(readFile(dir / "one" / (name + ".npy")) == readFile(dir / "two" / (name + ".npy")));
    CHECK(readFile(dir / "one" / "loss" / (name + ".csv")) == readFile(dir / "two" / "loss" / (name + ".csv")));
  }
  const CommandResult again = runTuv(args + " --out " + (dir / "two").string());
  CHECK_THAT(again.output, Catch::Contains("nothing to do"));
}

TEST_CASE("tuv optimize: NaN, UVs outside [0,1] and size mismatches are refused", "[optimize][bad-input]") {
  const fs::path dir = freshDir("optimize_bad");
  fs::create_directories(dir / "frames");
  fs::create_directories(dir / "iuv");
  cv::Mat frame(16, 16, CV_8UC4, cv::Scalar(50, 100, 150, 255));
  cv::imwrite((dir / "frames" / "f.png").string(), frame);
  cv::Mat iuv(16, 16, CV_32FC3, cv::Scalar(1, 0.5, 0.5));
  const std::string base = "optimize --frames " + (dir / "frames").string() + " --iuv " + (dir / "iuv").string() +
                           " --steps 2 --background none --out " + (dir / "out").string();
  auto expect = [&](const cv::Mat& m, const std::string& what) {
    writeFloatNpy(dir / "iuv" / "f.npy", m);
    const CommandResult r = runTuv(base);
    INFO(r.output);
    CHECK(r.exitCode == 1);
    CHECK_THAT(r.output, Catch::StartsWith("tuv: error: ") && Catch::Contains("f.npy") && Catch::Contains(what));
    CHECK_FALSE(fs::exists(dir / "out" / "f.npy"));
  };
  cv::Mat nan = iuv.clone();
  nan.at<cv::Vec3f>(3, 4)[1] = std::numeric_limits<float>::quiet_NaN();
  expect(nan, "non-finite");
  cv::Mat inf = iuv.clone();
  inf.at<cv::Vec3f>(5, 5)[2] = std::numeric_limits<float>::infinity();
  expect(inf, "non-finite");
  cv::Mat outside = iuv.clone();
  outside.at<cv::Vec3f>(2, 2)[1] = 1.5f;
  expect(outside, "outside [0, 1]");
  expect(cv::Mat(8, 16, CV_32FC3, cv::Scalar(1, 0.5, 0.5)), "but its frame");
}

TEST_CASE("coarse to fine: the moves found on smaller copies carry down and the loss still falls", "[optimize]") {
  SynthParams p;
  p.width = p.height = 128;
  p.tile = 64;
  const SynthScene scene(p);
  const SynthFrame f = scene.frame(3);
  const cv::Mat image = gatherReference(f.truth, scene.texture(), scene.atlas(), Sampling::Bilinear);
  // Start from the raw (jittered, folded) UVs of the body.
  UvMap start = f.raw.clone();
  start.keepInside(f.mask());
  UvOptimizer opt(testDevice());
  OptimizeParams params;
  params.steps = 30;
  params.levels = 3;
  std::vector<LossRecord> curve;
  const UvMap out = opt.optimize(image, start, scene.atlas(), params, &curve);
  const ObjectiveValue before =
      evaluateObjective({scene.atlas(), image, start.part}, pixelTilePositions(start, 64), params.weights);
  CHECK(curve.back().value.total() < before.total());
  CHECK(cv::countNonZero(out.part != start.part) == 0);  // parts stay fixed
  double lo, hi;
  cv::minMaxLoc(out.uv.reshape(1), &lo, &hi);
  CHECK(lo >= 0);
  CHECK(hi <= 1);
}
