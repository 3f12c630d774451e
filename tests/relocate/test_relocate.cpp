// Temporal relocation (host/relocate): flow, colour check, patch matching, composition, and the
// sequence stage on a synthetic skirt with ground truth.
#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/io/frames.hpp"
#include "host/io/iuv_io.hpp"
#include "host/pipeline/demo.hpp"
#include "host/pipeline/extend_job.hpp"
#include "host/pipeline/optimize_job.hpp"
#include "host/pipeline/relocate_job.hpp"
#include "host/relocate/relocation.hpp"
#include "host/synth/synth.hpp"
#include "host/texture/texture.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
const AtlasLayout kAtlas = AtlasLayout::densePose(64);

// A smooth random pattern with features at several scales (what flow and patches can lock on).
cv::Mat pattern(cv::Size size, uint32_t seed) {
  cv::RNG rng(seed);
  cv::Mat out(size, CV_32FC3, cv::Scalar::all(0));
  for (double sigma : {1.5, 4.0}) {
    cv::Mat noise(size, CV_32FC3);
    rng.fill(noise, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(1));
    cv::GaussianBlur(noise, noise, cv::Size(0, 0), sigma);
    cv::normalize(noise, noise, 0, 0.5, cv::NORM_MINMAX);
    out += noise;
  }
  return out;
}

// An atlas (CV_32FC4) whose tile `part` shows `tileColours` inside `used` (tile coordinates).
cv::Mat atlasWith(int part, const cv::Mat& tileColours, const cv::Rect& used) {
  cv::Mat atlas(kAtlas.size(), CV_32FC4, cv::Scalar::all(0));
  const cv::Rect tile = kAtlas.tileRect(part);
  for (int y = used.y; y < used.br().y; ++y)
    for (int x = used.x; x < used.br().x; ++x) {
      const cv::Vec3f c = tileColours.at<cv::Vec3f>(y, x);
      atlas.at<cv::Vec4f>(tile.y + y, tile.x + x) = {c[0], c[1], c[2], 1};
    }
  return atlas;
}

const std::vector<float> kUnitScales(kAtlas.parts() + 1, 1.0f);

// Mean |Q(u) - (u + shift)| over the texels of `inner` (tile coordinates) of tile `part`.
double meanError(const Correspondence& c, int part, const cv::Rect& inner, cv::Point2f shift) {
  const cv::Rect tile = kAtlas.tileRect(part);
  double sum = 0;
  int n = 0;
  for (int y = inner.y; y < inner.br().y; ++y)
    for (int x = inner.x; x < inner.br().x; ++x) {
      const cv::Vec2f q = c.q.at<cv::Vec2f>(tile.y + y, tile.x + x);
      sum += std::hypot(q[0] - (tile.x + x + shift.x), q[1] - (tile.y + y + shift.y));
      ++n;
    }
  return sum / n;
}
}  // namespace

TEST_CASE("relocation: Q is the identity when T_t is T_o, and P^f is then P^o", "[relocate]") {
  const cv::Mat colours = pattern({64, 64}, 1);
  const cv::Mat t = atlasWith(2, colours, {8, 8, 48, 48});
  RelocateStats stats;
  const Correspondence c = relocate(t, t, kAtlas, RelocateParams{}, kUnitScales, &stats);
  CHECK(stats.texels == 48 * 48);
  CHECK(stats.flow == stats.texels);  // all confirmed by the colour check
  CHECK(meanError(c, 2, {8, 8, 48, 48}, {0, 0}) < 0.05);
  // P^o pointing inside the used region: P^f equals it.
  UvMap po(10, 10);
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 10; ++x) {
      po.part.at<uint8_t>(y, x) = 2;
      po.uv.at<cv::Vec2f>(y, x) = {(12 + 4 * x) / 63.0f, 1 - (12 + 4 * y) / 63.0f};
    }
  const UvMap pf = composeUv(po, c, kAtlas);
  CHECK(maxAbsDiff(pf.uv, po.uv) * 63 < 0.1);  // texels
  CHECK(cv::countNonZero(pf.part != po.part) == 0);
}

TEST_CASE("relocation: a known shift per tile is recovered, tiles independently", "[relocate]") {
  const cv::Mat colours = pattern({64, 64}, 2);
  // T_o shows the pattern; T_t shows it moved: T_t(u) = T_o(u + shift), a different shift per tile.
  const cv::Point shiftA(3, -2), shiftB(-4, 1);
  cv::Mat o = atlasWith(2, colours, {4, 4, 56, 56});
  atlasWith(9, colours, {4, 4, 56, 56})(kAtlas.tileRect(9)).copyTo(o(kAtlas.tileRect(9)));
  cv::Mat t(kAtlas.size(), CV_32FC4, cv::Scalar::all(0));
  for (auto [part, shift] : {std::pair{2, shiftA}, std::pair{9, shiftB}}) {
    const cv::Rect tile = kAtlas.tileRect(part);
    for (int y = 12; y < 52; ++y)
      for (int x = 12; x < 52; ++x)
        t.at<cv::Vec4f>(tile.y + y, tile.x + x) = o.at<cv::Vec4f>(tile.y + y + shift.y, tile.x + x + shift.x);
  }
  RelocateParams params;
  params.smoothing = 0;
  for (FlowMethod m : {FlowMethod::Farneback, FlowMethod::Dis}) {
    params.flow = m;
    const Correspondence c = relocate(t, o, kAtlas, params, kUnitScales);
    const double errA = meanError(c, 2, {16, 16, 32, 32}, shiftA), errB = meanError(c, 9, {16, 16, 32, 32}, shiftB);
    INFO(flowMethodName(m) << ": mean error " << errA << " / " << errB << " texels");
    CHECK(errA < 0.5);
    CHECK(errB < 0.5);
  }
}

TEST_CASE("relocation: the colour check rejects planted wrong matches and spots T_o holes", "[relocate]") {
  const cv::Mat colours = pattern({64, 64}, 3);
  cv::Mat o = atlasWith(5, colours, {0, 0, 64, 64});
  const cv::Rect tile = kAtlas.tileRect(5);
  // Make one corner of T_o a flat colour far from everything else, and one a hole.
  o(cv::Rect(tile.x + 48, tile.y + 48, 16, 16)).setTo(cv::Scalar(1, 0, 1, 1));
  o(cv::Rect(tile.x, tile.y + 48, 16, 16)).setTo(cv::Scalar::all(0));
  const cv::Mat t = o.clone();
  Correspondence c = Correspondence::identity(kAtlas.size(), t);
  // Planted: texels of the top rows point at the flat corner (wrong colour) or at the hole.
  std::vector<cv::Point> wrong, intoHole;
  for (int x = 0; x < 64; x += 4) {
    wrong.push_back({tile.x + x, tile.y + 2});
    intoHole.push_back({tile.x + x, tile.y + 6});
  }
  for (const auto& u : wrong) c.q.at<cv::Vec2f>(u) = {float(tile.x + 56), float(tile.y + 56)};
  for (const auto& u : intoHole) c.q.at<cv::Vec2f>(u) = {float(tile.x + 8), float(tile.y + 56)};
  checkColours(t, o, tile, 30, 1, c);
  for (const auto& u : wrong) CHECK(int(c.source.at<uint8_t>(u)) == int(TexelSource::None));
  for (const auto& u : intoHole) CHECK(int(c.source.at<uint8_t>(u)) == int(TexelSource::IntoHole));
  // The untouched texels keep their (right) identity match.
  int kept = 0, total = 0;
  for (int y = 10; y < 40; ++y)
    for (int x = 0; x < 64; ++x, ++total)
      kept += c.source.at<uint8_t>(tile.y + y, tile.x + x) == uint8_t(TexelSource::Flow);
  CHECK(kept == total);
}

TEST_CASE("relocation: patch matching finds a planted patch", "[relocate]") {
  const cv::Mat colours = pattern({64, 64}, 4);
  const cv::Mat o = atlasWith(3, colours, {0, 0, 64, 64});
  const cv::Rect tile = kAtlas.tileRect(3);
  // T_t holds a 12 x 12 patch of T_o taken from (40, 30), placed at (10, 10).
  cv::Mat t(kAtlas.size(), CV_32FC4, cv::Scalar::all(0));
  o(cv::Rect(tile.x + 40, tile.y + 30, 12, 12)).copyTo(t(cv::Rect(tile.x + 10, tile.y + 10, 12, 12)));
  Correspondence c;
  c.q = cv::Mat(kAtlas.size(), CV_32FC2, cv::Scalar(0, 0));
  c.source = cv::Mat(kAtlas.size(), CV_8UC1, cv::Scalar(0));  // every texel of T_t to be matched
  PatchMatchParams params;
  params.priorWeight = 0;  // nothing settled to predict from: the pattern alone decides
  matchPatches(t, o, tile, 30, params, 1, 7, c);
  int found = 0;
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 12; ++x) {
      const cv::Point u(tile.x + 10 + x, tile.y + 10 + y);
      const cv::Vec2f q = c.q.at<cv::Vec2f>(u);
      found += c.source.at<uint8_t>(u) == uint8_t(TexelSource::Matched) && q[0] == tile.x + 40 + x &&
               q[1] == tile.y + 30 + y;
    }
  INFO(found << " of 144 texels found their planted position");
  CHECK(found >= 0.9 * 144);
}

TEST_CASE("denseTexture fills the gaps between a small frame's pixels with their interpolation",
          "[relocate][texture]") {
  // A 12 x 12 frame whose UVs spread each pixel over 4 texels; colour linear in x and y.
  UvMap uv(12, 12);
  cv::Mat image(12, 12, CV_32FC4);
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 12; ++x) {
      uv.part.at<uint8_t>(y, x) = 1;
      uv.uv.at<cv::Vec2f>(y, x) = {(4 + 4 * x) / 63.0f, 1 - (4 + 4 * y) / 63.0f};
      image.at<cv::Vec4f>(y, x) = {x / 11.0f, y / 11.0f, 0.5f, 1};
    }
  WarpKernels warp(testDevice());
  const cv::Mat sparse = warp.splat(image, uv, kAtlas, Sampling::Bilinear);
  const cv::Mat dense = denseTexture(warp, image, uv, kAtlas);
  const cv::Rect footprint(4, 4, 45, 45);
  cv::Mat a1, a2;
  cv::extractChannel(sparse(footprint), a1, 3);
  cv::extractChannel(dense(footprint), a2, 3);
  CHECK(cv::countNonZero(a1 >= 1) < 0.5 * footprint.area());
  CHECK(cv::countNonZero(a2 >= 1) == footprint.area());
  double worst = 0;
  for (int y = footprint.y; y < footprint.br().y; ++y)
    for (int x = footprint.x; x < footprint.br().x; ++x) {
      const cv::Vec4f v = dense.at<cv::Vec4f>(y, x);
      worst = std::max({worst, std::abs(v[0] - (x - 4) / 44.0), std::abs(v[1] - (y - 4) / 44.0)});
    }
  CHECK(worst < 1e-3);
}

TEST_CASE("tuv relocate on a synthetic skirt: less drift and a higher PSNR than P^o, resumable", "[relocate][synth]") {
  const fs::path dir = freshDir("relocate_synth");
  const fs::path seq = makeSynth(dir / "seq", 8);
  ExtendJob extend;
  extend.frames = dir / "seq" / "frames";
  extend.iuv = dir / "seq" / "iuv";
  extend.out = dir / "ext";
  extend.masks.background = "alpha";
  extend.quiet = true;
  runExtendJob(extend);
  OptimizeJob optimize;
  optimize.frames = extend.frames;
  optimize.iuv = extend.out;
  optimize.out = dir / "opt";
  optimize.masks.background = "alpha";
  optimize.quiet = true;
  runOptimizeJob(optimize);
  RelocateJob job;
  job.frames = extend.frames;
  job.iuv = optimize.out;
  job.out = dir / "rel";
  job.masks.background = "alpha";
  job.quiet = true;
  const RelocateReport r = runRelocateJob(job);
  REQUIRE(r.textureWritten);
  const SequenceQuality po = measureOnSynth(seq, optimize.out, dir / "m_po", "", true);
  const SequenceQuality pf = measureOnSynth(seq, job.out, dir / "m_pf", "", true, r.texture);
  std::printf(
      "synthetic skirt, 8 frames: P^o PSNR %.2f dB drift %.3f -> P^f PSNR %.2f dB drift %.3f; T_o coverage "
      "%.1f -> %.1f %%\n",
      po.psnr, po.drift.mean, pf.psnr, pf.drift.mean, 100 * r.coverageBefore, 100 * r.coverageAfter);
  CHECK(pf.drift.mean <= 0.5 * po.drift.mean);  // the acceptance
  CHECK(pf.psnr > po.psnr + 1);
  CHECK(r.coverageAfter > r.coverageBefore);

  // Resume: with the last frame's output gone, only that frame is redone, to the same bytes.
  const fs::path last = job.out / "frame7.npy";
  const std::string before = readFile(last);
  fs::remove(last);
  const RelocateReport again = runRelocateJob(job);
  CHECK(again.run.processed == 1);
  CHECK(again.run.skipped == 7);
  CHECK(readFile(last) == before);
}

TEST_CASE("tuv relocate: independent frames on two devices give the same bytes as on one", "[relocate][scheduler]") {
  const fs::path dir = freshDir("relocate_devices");
  makeSynth(dir / "seq", 4, 96, 32);
  const std::string args = "relocate --independent --frames " + (dir / "seq" / "frames").string() + " --iuv " +
                           (dir / "seq" / "iuv").string() + " --tile 32";
  const CommandResult one = runTuv(args + " --devices 0 --out " + (dir / "one").string());
  const CommandResult two = runTuv(args + " --devices all --out " + (dir / "two").string());
  INFO(one.output << two.output);
  REQUIRE(one.exitCode == 0);
  REQUIRE(two.exitCode == 0);
  for (int t = 0; t < 4; ++t) {
    const std::string name = "frame" + std::to_string(t) + ".npy";
    CHECK(readFile(dir / "one" / name) == readFile(dir / "two" / name));
  }
  CHECK(readFile(dir / "one" / "texture" / "texture.png") == readFile(dir / "two" / "texture" / "texture.png"));
}

TEST_CASE("tuv relocate refuses bad input and bad flags before writing anything", "[relocate][bad-input]") {
  const fs::path dir = freshDir("relocate_bad");
  makeSynth(dir / "seq", 2, 64, 16);
  const std::string base = "relocate --frames " + (dir / "seq" / "frames").string() + " --tile 16 --iuv ";
  auto expect = [&](const std::string& args, const std::string& what, int code) {
    const CommandResult r = runTuv(base + args);
    INFO(r.output);
    CHECK(r.exitCode == code);
    CHECK_THAT(r.output, Catch::StartsWith("tuv: error: ") && Catch::Contains(what));
  };
  const std::string iuv = (dir / "seq" / "iuv").string();
  expect(iuv + " --reference 5 --out " + (dir / "a").string(), "--reference 5: no such frame", 2);
  expect(iuv + " --shard 0/2 --out " + (dir / "b").string(), "--shard needs --independent", 2);
  expect(iuv + " --flow lk --out " + (dir / "c").string(), "--flow: must be farneback or dis, not 'lk'", 2);
  // An IUV of the wrong size: named, exit 1, no output.
  fs::create_directories(dir / "iuv");
  writeIuvNpy(dir / "iuv" / "frame0.npy", readIuv(listIuvFiles(dir / "seq" / "iuv")[0]));
  writeIuvNpy(dir / "iuv" / "frame1.npy", UvMap(32, 32));
  expect((dir / "iuv").string() + " --out " + (dir / "d").string(), "frame1.npy", 1);
  CHECK_FALSE(fs::exists(dir / "d" / "frame1.npy"));
  CHECK_FALSE(fs::exists(dir / "a"));
}
