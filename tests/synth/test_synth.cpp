// `tuv synth`: ground truth that is self-consistent, raw IUV that is realistically deficient,
// determinism, sizes; and the texel-drift metric and the .flo format it relies on.
#include <catch2/catch.hpp>

#include <fstream>

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/io/flow_io.hpp"
#include "host/io/frames.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/metrics/metrics.hpp"
#include "host/pipeline/demo.hpp"
#include "host/pipeline/synth_job.hpp"
#include "host/texture/texture.hpp"
#include "host/warp/warp.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
fs::path synthesize(const std::string& name, int frames, int w, int h, uint64_t seed = 1,
                    const std::string& garment = "skirt") {
  const fs::path dir = freshDir(name);
  SynthJob job;
  job.params.frames = frames;
  job.params.width = w;
  job.params.height = h;
  job.params.seed = seed;
  job.params.garment = garment;
  job.out = dir / "seq";
  job.quiet = true;
  runSynth(job);
  return job.out;
}

std::string name(int t) { return "frame" + std::to_string(t); }

}  // namespace

TEST_CASE("texel drift: known answers", "[metrics]") {
  std::mt19937 rng(30);
  const UvMap a = randomUvMap(20, 16, 3, 1.0, rng);
  const cv::Mat zero(a.size(), CV_32FC2, cv::Scalar(0, 0)), followable(a.size(), CV_8UC1, cv::Scalar(0));
  DriftAccumulator same;
  same.add(a, a, zero, followable);
  CHECK(same.stats().mean == 0);
  CHECK(same.stats().pixels == a.validCount());
  // Every UV moved by (3, 4) texels of a 201-texel tile: 5 texels, everywhere.
  UvMap shifted = a.clone();
  shifted.uv += cv::Scalar(3.0 / 200, 4.0 / 200);
  DriftAccumulator moved({201, 20});
  moved.add(a, shifted, zero, followable);
  CHECK(moved.stats().mean == Approx(5).epsilon(1e-4));
  CHECK(moved.stats().p95 == Approx(5).epsilon(1e-4));
  // The next frame is this one moved 2 px right, and the flow says so: no drift, except that
  // pixels leaving the frame find no UV (a fixed penalty each).
  UvMap next(a.width(), a.height());
  a.part(cv::Rect(0, 0, 18, 16)).copyTo(next.part(cv::Rect(2, 0, 18, 16)));
  a.uv(cv::Rect(0, 0, 18, 16)).copyTo(next.uv(cv::Rect(2, 0, 18, 16)));
  const cv::Mat right(a.size(), CV_32FC2, cv::Scalar(2, 0));
  DriftAccumulator tracked({200, 20});
  tracked.add(a, next, right, followable);
  const DriftStats s = tracked.stats();
  CHECK(s.partChanges == static_cast<size_t>(cv::countNonZero(a.part(cv::Rect(18, 0, 2, 16)))));
  CHECK(s.mean == Approx(20.0 * s.partChanges / s.pixels).margin(1e-4));
  // Occluded pixels are left out.
  DriftAccumulator none;
  none.add(a, shifted, zero, cv::Mat(a.size(), CV_8UC1, cv::Scalar(255)));
  CHECK(none.stats().pixels == 0);
}

TEST_CASE(".flo files round-trip and bad ones are refused", "[io][bad-input]") {
  const fs::path dir = freshDir("flo");
  cv::Mat flow(7, 9, CV_32FC2);
  cv::randu(flow, -5, 5);
  writeFlow(dir / "a.flo", flow);
  CHECK(cv::norm(readFlow(dir / "a.flo"), flow, cv::NORM_INF) == 0);
  const std::string bytes = readFile(dir / "a.flo");
  std::ofstream(dir / "cut.flo", std::ios::binary) << bytes.substr(0, bytes.size() - 10);
  CHECK_THROWS_WITH(readFlow(dir / "cut.flo"), Catch::Contains("cut.flo") && Catch::Contains("truncated"));
  std::ofstream(dir / "junk.flo") << "hello there, not a flow";
  CHECK_THROWS_WITH(readFlow(dir / "junk.flo"), Catch::Contains("PIEH"));
  CHECK_THROWS_WITH(readFlow(dir / "none.flo"), Catch::Contains("no such file"));
}

TEST_CASE("synthetic ground truth is self-consistent: frames re-render at >= 40 dB, drift <= 0.05", "[synth]") {
  const fs::path seq = synthesize("synth_truth", 10, 160, 128);
  const AtlasLayout atlas = AtlasLayout::densePose(200);
  const cv::Mat texture = readTexture(seq / "gt" / "texture.png");
  WarpKernels warp(testDevice());
  DriftAccumulator drift;
  UvMap previous;
  for (int t = 0; t < 10; ++t) {
    const cv::Mat frame = readImage(seq / "frames" / (name(t) + ".png"));
    const UvMap truth = readIuv(seq / "gt" / "iuv" / (name(t) + ".npy"));
    const cv::Mat mask = computeMask(frame, name(t), "", MaskOptions{"", "alpha"});
    CHECK(cv::countNonZero((truth.part > 0) != mask) == 0);  // the truth covers exactly the foreground
    const cv::Mat rendered = toBgr8(warp.gather(truth, texture, atlas, Sampling::Bilinear));
    cv::Mat bgr;
    cv::cvtColor(frame, bgr, cv::COLOR_BGRA2BGR);
    CHECK(foregroundPsnr(rendered, bgr, mask) >= 40);
    if (t > 0)
      drift.add(previous, truth, readFlow(seq / "gt" / "flow" / (name(t - 1) + ".flo")),
                readImage(seq / "gt" / "occlusion" / (name(t - 1) + ".png")));
    previous = truth;
  }
  const DriftStats s = drift.stats();
  INFO("true drift mean " << s.mean << ", p95 " << s.p95 << " over " << s.pixels << " px");
  CHECK(s.mean <= 0.05);
  CHECK(s.pixels > 0);
  CHECK_FALSE(fs::exists(seq / "gt" / "flow" / (name(9) + ".flo")));  // no flow after the last frame
  CHECK(fs::exists(seq / "contact_sheet.png"));
  CHECK_THAT(readFile(seq / "meta.json"), Catch::Contains("\"garment\": \"skirt\""));
}

TEST_CASE("raw IUV is realistically deficient: coverage 65-90 %, 8 dB worse, 10x the drift", "[synth]") {
  const fs::path seq = synthesize("synth_raw", 24, 256, 256);
  const fs::path work = seq.parent_path();
  const SequenceQuality truth = measureOnSynth(seq, seq / "gt" / "iuv", work / "truth", "", true);
  const SequenceQuality raw = measureOnSynth(seq, seq / "iuv", work / "raw", "", true);
  INFO("coverage " << raw.coverage << "; PSNR true " << truth.psnr << " raw " << raw.psnr << "; drift true "
                   << truth.drift.mean << " raw " << raw.drift.mean);
  for (int t = 0; t < 24; ++t) {
    const cv::Mat frame = readImage(seq / "frames" / (name(t) + ".png"));
    const cv::Mat mask = computeMask(frame, name(t), "", MaskOptions{"", "alpha"});
    UvMap uv = readIuv(seq / "iuv" / (name(t) + "_IUV.png"));
    const double coverage = cv::countNonZero((uv.part > 0) & mask) / double(cv::countNonZero(mask));
    CHECK(coverage >= 0.65);
    CHECK(coverage <= 0.90);
    CHECK(cv::countNonZero((uv.part > 0) & ~mask) > 0);  // some spill past the silhouette
  }
  CHECK(truth.coverage == Approx(1.0));
  CHECK(raw.psnr <= truth.psnr - 8);
  CHECK(raw.drift.mean >= 10 * truth.drift.mean);
  CHECK(raw.drift.mean >= 1.0);
}

TEST_CASE("synth is deterministic, resumable, and refuses to mix parameters", "[synth]") {
  const fs::path a = synthesize("synth_a", 5, 128, 128, 7);
  const fs::path b = synthesize("synth_b", 5, 128, 128, 7);
  const fs::path c = synthesize("synth_c", 5, 128, 128, 8);
  const auto fa = allFiles(a), fb = allFiles(b), fc = allFiles(c);
  CHECK(fa.size() == 5 * 3 + 4 * 2 + 3);  // frames, iuv, gt/iuv; flows, occlusions; texture, meta, sheet
  CHECK(fa == fb);
  CHECK(fa.at("frames/frame3.png") != fc.at("frames/frame3.png"));
  CHECK(fa.at("gt/texture.png") != fc.at("gt/texture.png"));
  // A frame removed is made again, the same.
  fs::remove(a / "iuv" / "frame2_IUV.png");
  SynthJob again;
  again.params.frames = 5;
  again.params.width = again.params.height = 128;
  again.params.seed = 7;
  again.out = a;
  again.quiet = true;
  runSynth(again);
  CHECK(allFiles(a) == fb);
  again.params.seed = 9;
  CHECK_THROWS_WITH(runSynth(again), Catch::Contains("meta.json") && Catch::Contains("other parameters"));
}

TEST_CASE("synth sizes from 128x128 to 1920x1080, and every garment", "[synth]") {
  for (const char* garment : {"dress", "trousers", "none"}) {
    const fs::path seq = synthesize(std::string("synth_") + garment, 2, 128, 128, 1, garment);
    CHECK(fs::exists(seq / "gt" / "flow" / "frame0.flo"));
  }
  const fs::path big = synthesize("synth_1080p", 2, 1920, 1080);
  const cv::Mat frame = readImage(big / "frames" / "frame1.png");
  CHECK(frame.size() == cv::Size(1920, 1080));
  const UvMap truth = readIuv(big / "gt" / "iuv" / "frame1.npy");
  CHECK(truth.validCount() > 1920 * 1080 / 20);
}

TEST_CASE("tuv synth: bad arguments are usage errors", "[synth][cli][bad-input]") {
  const fs::path dir = freshDir("synth_cli");
  for (const std::string& bad :
       {"--size 10x10", "--size big", "--garment cape", "--motion wild", "--noise -1", "--frames 0"}) {
    const CommandResult r = runTuv("synth --out " + (dir / "x").string() + " " + bad);
    INFO(bad << ": " << r.output);
    CHECK(r.exitCode == 2);
    CHECK_THAT(r.output, Catch::StartsWith("tuv: error: "));
  }
  CHECK_FALSE(fs::exists(dir / "x"));
}
