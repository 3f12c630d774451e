// UV extension: the spring solve, the labelling rules, the stage's guarantees, and the
// acceptance figures on the official sample and on a synthetic sequence.
#include <catch2/catch.hpp>

#include <fstream>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "host/core/errors.hpp"
#include "host/extend/labelling.hpp"
#include "host/io/iuv_io.hpp"
#include "host/pipeline/demo.hpp"
#include "host/pipeline/extend_job.hpp"
#include "solvers/mass_spring.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
double norm(cv::Point2d p) { return std::sqrt(p.dot(p)); }

// A 60 x 40 map: a "torso" block (part 2) with a smooth UV ramp in the middle, a mask that is
// wider (a skirt) on both sides.
struct Scene {
  UvMap raw{60, 40};
  cv::Mat mask = cv::Mat(40, 60, CV_8UC1, cv::Scalar(0));
};
Scene torsoInSkirt() {
  Scene s;
  for (int y = 5; y < 35; ++y)
    for (int x = 20; x < 40; ++x) {
      s.raw.part.at<uint8_t>(y, x) = 2;
      s.raw.uv.at<cv::Vec2f>(y, x) = cv::Vec2f(0.3f + 0.02f * (x - 20), 0.8f - 0.02f * (y - 5));
    }
  s.mask(cv::Rect(8, 3, 44, 34)).setTo(255);
  return s;
}
}  // namespace

TEST_CASE("the spring solve reaches force balance on configurations with a known equilibrium", "[extend][solver]") {
  MassSpringSolver solver;
  // Four equal springs at the corners of a square: balance at its centre.
  const std::vector<Spring> square = {{{10, 0}, 10}, {{-10, 0}, 10}, {{0, 10}, 10}, {{0, -10}, 10}};
  const SpringSolution a = solver.solve({3, -2}, square, SpringPhase::Pull);
  CHECK(norm(a.position) < 1e-6);
  CHECK(a.force < 1e-6);
  CHECK(norm(MassSpringSolver::netForce(a.position, square, SpringPhase::Pull)) < 1e-6);
  // Rest lengths that are the distances to a point X: X is the equilibrium (trilateration).
  const cv::Point2d x(5, 7);
  std::vector<Spring> tri;
  for (cv::Point2d p : {cv::Point2d(0, 0), cv::Point2d(20, 3), cv::Point2d(4, 25), cv::Point2d(-6, 12)})
    tri.push_back({p, norm(p - x)});
  const SpringSolution b = solver.solve({1, 1}, tri, SpringPhase::Pull);
  CHECK(norm(b.position - x) < 1e-6);
  CHECK(b.force < 1e-6);
  // Pushing: compressed springs only. A point too close to two anchors moves until no spring is
  // compressed, and no stretched spring pulls it back.
  const std::vector<Spring> close = {{{0, 0}, 5}, {{2, 0}, 5}};
  const SpringSolution c = solver.solve({1, 0.5}, close, SpringPhase::Push);
  CHECK(c.force < 1e-5);
  CHECK(norm(c.position - cv::Point2d(0, 0)) >= 5 - 1e-4);
  CHECK(norm(c.position - cv::Point2d(2, 0)) >= 5 - 1e-4);
  // Analytic force matches a finite difference of the energy.
  auto energy = [&](cv::Point2d p) {
    double e = 0;
    for (const Spring& s : tri) e += 0.5 * std::pow(norm(s.anchor - p) - s.rest, 2);
    return e;
  };
  const cv::Point2d p(2, 3), f = MassSpringSolver::netForce(p, tri, SpringPhase::Pull);
  const double h = 1e-5;
  CHECK(f.x == Approx(-(energy(p + cv::Point2d(h, 0)) - energy(p - cv::Point2d(h, 0))) / (2 * h)).epsilon(1e-5));
  CHECK(f.y == Approx(-(energy(p + cv::Point2d(0, h)) - energy(p - cv::Point2d(0, h))) / (2 * h)).epsilon(1e-5));
}

TEST_CASE("extension fills the mask, never writes outside it, and is deterministic", "[extend]") {
  const Scene s = torsoInSkirt();
  ExtendStats stats;
  const UvMap e = extendUv(s.raw, s.mask, cv::Mat(), ExtendParams{}, &stats);
  CHECK(cv::countNonZero((e.part > 0) & (s.mask == 0)) == 0);
  CHECK(cv::countNonZero((e.part == 0) & (s.mask > 0)) == 0);
  CHECK(stats.coverageAfter == 1.0);
  CHECK(stats.pointsAdded == static_cast<size_t>(cv::countNonZero(s.mask)) - 600);
  CHECK(stats.maxForce < 1e-3);
  // Raw UVs are kept as they are.
  const cv::Mat rawPx = s.raw.part > 0;
  CHECK(cv::norm(e.uv, s.raw.uv, cv::NORM_INF, rawPx) == 0);
  // Every UV stays in its tile.
  double lo, hi;
  cv::minMaxLoc(e.uv.reshape(1), &lo, &hi);
  CHECK(lo >= 0);
  CHECK(hi <= 1);
  // The same output with one thread as with many.
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const UvMap single = extendUv(s.raw, s.mask, cv::Mat(), ExtendParams{});
  cv::setNumThreads(threads);
  CHECK(cv::countNonZero(single.part != e.part) == 0);
  CHECK(cv::norm(single.uv, e.uv, cv::NORM_INF) == 0);
}

TEST_CASE("labels grow from torso, legs, arms and head, not from hands and feet", "[extend]") {
  Scene s = torsoInSkirt();
  // A hand (part 3) touching the skirt region on the left.
  for (int y = 20; y < 26; ++y)
    for (int x = 8; x < 12; ++x) {
      s.raw.part.at<uint8_t>(y, x) = 3;
      s.raw.uv.at<cv::Vec2f>(y, x) = cv::Vec2f(0.5f, 0.5f);
    }
  // And a region that only the hand reaches: mask pixels left of the hand, cut off from the rest.
  s.mask(cv::Rect(2, 20, 6, 6)).setTo(255);
  s.mask(cv::Rect(8, 3, 1, 34)).setTo(0);
  s.mask(cv::Rect(8, 20, 1, 6)).setTo(255);
  s.mask(cv::Rect(12, 3, 1, 17)).setTo(0);
  s.mask(cv::Rect(12, 26, 1, 11)).setTo(0);
  const UvMap e = extendUv(s.raw, s.mask, cv::Mat(), ExtendParams{});
  CHECK(e.part.at<uint8_t>(10, 15) == 2);  // the skirt continues the torso, though the hand is nearer
  CHECK(e.part.at<uint8_t>(30, 14) == 2);
  CHECK(e.part.at<uint8_t>(22, 13) == 2);  // two pixels from the hand, seven from the torso
  CHECK(e.part.at<uint8_t>(22, 3) == 3);   // only the hand reaches there
  CHECK(partMayGrow(2));
  CHECK(partMayGrow(23));
  CHECK_FALSE(partMayGrow(3));
  CHECK_FALSE(partMayGrow(6));
  // A user label map overrides: the right side of the skirt is the right upper leg (part 7).
  cv::Mat labels(s.mask.size(), CV_8UC1, cv::Scalar(0));
  labels(cv::Rect(40, 0, 20, 40)).setTo(7);
  const UvMap u = extendUv(s.raw, s.mask, labels, ExtendParams{});
  CHECK(u.part.at<uint8_t>(20, 45) == 7);
  CHECK(u.part.at<uint8_t>(20, 15) == 2);
}

TEST_CASE("single-chart (SMPL-style) UVs extend without labelling", "[extend]") {
  Scene s = torsoInSkirt();
  s.raw.part.setTo(1, s.raw.part > 0);
  ExtendParams p;
  p.singleChart = true;
  const UvMap e = extendUv(s.raw, s.mask, cv::Mat(), p);
  CHECK(cv::countNonZero(e.part == 1) == cv::countNonZero(s.mask));
}

TEST_CASE("extension refuses input it cannot extend, with the file named", "[extend][bad-input]") {
  const fs::path dir = freshDir("extend_bad");
  const Scene s = torsoInSkirt();
  fs::create_directories(dir / "frames");
  fs::create_directories(dir / "iuv");
  cv::Mat frame(40, 60, CV_8UC4, cv::Scalar(40, 80, 120, 0));
  frame.setTo(cv::Scalar(40, 80, 120, 255), s.mask);
  cv::imwrite((dir / "frames" / "f.png").string(), frame);
  // No UV at all.
  writeIuvPng(dir / "iuv" / "f_IUV.png", UvMap(60, 40));
  const std::string base = "extend --frames " + (dir / "frames").string() + " --out " + (dir / "out").string();
  CommandResult r = runTuv(base + " --iuv " + (dir / "iuv").string());
  CHECK(r.exitCode == 1);
  CHECK_THAT(r.output, Catch::Contains("f_IUV.png") && Catch::Contains("no raw UV lies inside the mask"));
  // UVs, but none inside the mask.
  UvMap outside(60, 40);
  outside.part(cv::Rect(0, 0, 5, 5)).setTo(2);
  writeIuvPng(dir / "iuv" / "f_IUV.png", outside);
  r = runTuv(base + " --iuv " + (dir / "iuv").string());
  CHECK(r.exitCode == 1);
  CHECK_THAT(r.output, Catch::Contains("no raw UV lies inside the mask"));
  // SMPL-style UV without I: a 2-channel array.
  std::string npy = "\x93NUMPY";
  npy += '\x01';
  npy += '\x00';
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (40, 60, 2), }";
  header.append(64 - (10 + header.size() + 1) % 64, ' ');
  header += '\n';
  npy += static_cast<char>(header.size());
  npy += '\x00';
  npy += header + std::string(40 * 60 * 2 * 4, '\0');
  fs::remove(dir / "iuv" / "f_IUV.png");
  std::ofstream(dir / "iuv" / "f.npy", std::ios::binary) << npy;
  r = runTuv(base + " --iuv " + (dir / "iuv").string());
  CHECK(r.exitCode == 1);
  CHECK_THAT(r.output, Catch::Contains("f.npy") && Catch::Contains("(H, W, 3)"));
  // Several parts, but --layout single.
  writeIuvNpy(dir / "iuv" / "f.npy", s.raw);
  r = runTuv(base + " --layout single --iuv " + (dir / "iuv").string());
  CHECK(r.exitCode == 1);
  CHECK_THAT(r.output, Catch::Contains("--layout single expects part 1"));
  CHECK_FALSE(fs::exists(dir / "out" / "f.npy"));
  // And the same input extends fine otherwise.
  r = runTuv(base + " --iuv " + (dir / "iuv").string());
  CHECK(r.exitCode == 0);
  CHECK(readIuv(dir / "out" / "f.npy").validCount() == static_cast<size_t>(cv::countNonZero(s.mask)));
}

TEST_CASE("official sample: coverage >= 99 % and PSNR above the official extension's 25.63 dB", "[extend][data]") {
  TUV_REQUIRE_DATA(data);
  const fs::path sample = data / "temporaluv-sample" / "setup_densepose";
  const fs::path dir = freshDir("extend_sample");
  ExtendJob job;
  job.frames = sample / "img.png";
  job.iuv = sample / "IUV_raw.png";
  job.out = dir / "ext";
  job.blackRawIsSpill = true;
  job.quiet = true;
  const ExtendReport r = runExtendJob(job);
  REQUIRE(r.stats.size() == 1);
  MaskOptions alpha;
  alpha.background = "alpha";
  const auto compat = selfRebuild(sample / "img.png", dir / "ext" / "img.npy", alpha, Sampling::Truncate);
  const auto bilinear = selfRebuild(sample / "img.png", dir / "ext" / "img.npy", alpha, Sampling::Bilinear);
  std::printf("official sample, extended: coverage %.2f %%, PSNR compat %.2f dB, bilinear %.2f dB\n",
              100 * bilinear[0].coverage, compat[0].psnr, bilinear[0].psnr);
  CHECK(bilinear[0].coverage >= 0.99);
  double lo, hi;
  cv::minMaxLoc(readIuv(dir / "ext" / "img.npy").uv.reshape(1), &lo, &hi);
  CHECK(lo >= 0);  // every UV stays inside its tile, texels at the tile's edge included
  CHECK(hi <= 1);
  CHECK(compat[0].psnr >= 25.63);
  CHECK(bilinear[0].psnr >= 25.63);
}

TEST_CASE("synthetic skirt: coverage >= 99 % and a PSNR gain over raw", "[extend][synth]") {
  const fs::path dir = freshDir("extend_synth");
  const fs::path seq = makeSynth(dir / "seq", 8);
  ExtendJob job;
  job.frames = dir / "seq" / "frames";
  job.iuv = dir / "seq" / "iuv";
  job.out = dir / "ext";
  job.quiet = true;
  const ExtendReport r = runExtendJob(job);
  for (const auto& [name, s] : r.stats) CHECK(s.coverageAfter >= 0.99);
  const SequenceQuality raw = measureOnSynth(seq, seq / "iuv", dir / "m_raw", "", true);
  const SequenceQuality ext = measureOnSynth(seq, job.out, dir / "m_ext", "", true);
  std::printf("synthetic skirt, 8 frames: coverage %.1f -> %.1f %%, PSNR %.2f -> %.2f dB, drift %.2f -> %.2f texels\n",
              100 * raw.coverage, 100 * ext.coverage, raw.psnr, ext.psnr, raw.drift.mean, ext.drift.mean);
  CHECK(ext.coverage >= 0.99);
  CHECK(ext.psnr > raw.psnr + 3);
}
