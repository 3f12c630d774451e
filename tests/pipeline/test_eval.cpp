// tuv eval: the table over variants of a synthetic sequence, its files, and bad input.
#include <catch2/catch.hpp>

#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "host/core/files.hpp"
#include "host/io/frame_input.hpp"
#include "host/io/image_file.hpp"
#include "host/metrics/lpips.hpp"
#include "host/metrics/metrics.hpp"
#include "host/pipeline/eval_job.hpp"
#include "host/synth/synth.hpp"
#include "host/warp/warp.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
fs::path smallSynth(const fs::path& dir) { return makeSynth(dir / "seq", 4, 96, 32); }
}  // namespace

TEST_CASE("tuv eval: true UVs beat raw ones on every measure, LPIPS is unavailable, files for Python", "[eval]") {
  const fs::path dir = freshDir("eval_table");
  const fs::path seq = smallSynth(dir);
  const CommandResult r =
      runTuv("eval --frames " + (seq / "frames").string() + " --tile 32 --uv true=" + (seq / "gt" / "iuv").string() +
             " --uv raw=" + (seq / "iuv").string() + " --renders frames=" + (seq / "frames").string() + " --video " +
             (dir / "out" / "side.mp4").string() + " --retexture " + (seq / "gt" / "texture.png").string() + " --out " +
             (dir / "out").string());
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  CHECK_THAT(r.output, Catch::Contains("| variant | coverage | PSNR fg (dB)") && Catch::Contains("unavailable"));
  const nlohmann::json j = nlohmann::json::parse(readFile(dir / "out" / "eval.json"));
  REQUIRE(j["variants"].size() == 3);
  const auto& t = j["variants"][0];
  const auto& raw = j["variants"][1];
  const auto& frames = j["variants"][2];
  CHECK(t["variant"] == "true");
  CHECK(t["psnr_fg"].get<double>() > raw["psnr_fg"].get<double>());
  CHECK(t["coverage"].get<double>() > raw["coverage"].get<double>());
  CHECK(t["drift_mean"].get<double>() < 0.01);        // the true UVs are coherent
  CHECK(raw["drift_mean"].get<double>() > 0.3);       // texels of a 32-texel tile
  CHECK(t["drift_part_changes"].get<double>() == 0);  // the true parts follow the true flow
  CHECK(raw["drift_part_changes"].get<double>() > 0);
  CHECK(raw["drift_part_changes"].get<double>() < 0.5);
  CHECK(t["tof"].get<double>() < raw["tof"].get<double>());
  CHECK(t["lpips"].is_null());
  // The input frames as a rendered variant: a perfect score, and no UV measures.
  CHECK(frames["ssim"].get<double>() == Approx(1.0));
  CHECK(frames["tof"].get<double>() < 1e-6);
  CHECK(frames["tdiff"].is_null());
  CHECK(fs::exists(dir / "out" / "eval.csv"));
  CHECK(fs::exists(dir / "out" / "eval.md"));
  CHECK(fs::exists(dir / "out" / "true" / "frames.csv"));
  CHECK(fs::file_size(dir / "out" / "side.mp4") > 1000);
  CHECK(fs::exists(dir / "out" / "side.png"));
}

TEST_CASE("tuv eval --lpips: a model with LPIPS's interface is loaded and fed RGB in [-1, 1]", "[eval]") {
  // tests/data/meanabs_distance.onnx computes mean |in0 - in1| (tests/data/make_meanabs_onnx.py):
  // a known answer for the plumbing, not LPIPS.
  const fs::path model = fs::path(TUV_SOURCE_DIR) / "tests" / "data" / "meanabs_distance.onnx";
  LpipsModel m(model);
  cv::Mat a(20, 24, CV_8UC3, cv::Scalar(10, 100, 200)), b(20, 24, CV_8UC3, cv::Scalar(40, 100, 140));
  // |B| 30, |G| 0, |R| 60 levels: mean 30 levels, 30 / 127.5 in [-1, 1] units.
  CHECK(m.distance(a, b) == Approx(30 / 127.5).epsilon(1e-5));
  CHECK(m.distance(a, a) == Approx(0).margin(1e-7));

  const fs::path dir = freshDir("eval_lpips");
  const fs::path seq = smallSynth(dir);
  const CommandResult r =
      runTuv("eval --frames " + (seq / "frames").string() + " --tile 32 --uv raw=" + (seq / "iuv").string() +
             " --renders frames=" + (seq / "frames").string() + " --lpips " + model.string() + " --out " +
             (dir / "out").string());
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  CHECK_THAT(r.output, !Catch::Contains("unavailable"));
  const nlohmann::json j = nlohmann::json::parse(readFile(dir / "out" / "eval.json"));
  CHECK(j["variants"][0]["lpips"].get<double>() > 0);
  CHECK(j["variants"][1]["lpips"].get<double>() == Approx(0).margin(1e-7));
  CHECK(j["variants"][1]["tlp"].get<double>() == Approx(0).margin(1e-7));
  // Not a model: named, refused.
  const CommandResult bad =
      runTuv("eval --frames " + (seq / "frames").string() + " --uv raw=" + (seq / "iuv").string() + " --lpips " +
             (seq / "meta.json").string() + " --out " + (dir / "bad").string());
  CHECK(bad.exitCode == 1);
  CHECK_THAT(bad.output, Catch::Contains("meta.json") && Catch::Contains("not an ONNX model"));
}

TEST_CASE("tuv eval refuses bad variants with the flag or file named", "[eval][bad-input]") {
  const fs::path dir = freshDir("eval_bad");
  const fs::path seq = smallSynth(dir);
  const std::string base = "eval --frames " + (seq / "frames").string() + " --tile 32 --out " + (dir / "out").string();
  auto expect = [&](const std::string& args, const std::string& what, int code) {
    const CommandResult r = runTuv(base + " " + args);
    INFO(r.output);
    CHECK(r.exitCode == code);
    CHECK_THAT(r.output, Catch::StartsWith("tuv: error: ") && Catch::Contains(what));
  };
  expect("", "nothing to evaluate", 2);
  expect("--uv " + (seq / "iuv").string(), "expected NAME=PATH", 2);
  expect("--uv a=" + (seq / "iuv").string() + " --uv a=" + (seq / "iuv").string(), "two variants are named a", 2);
  expect("--uv a=" + (dir / "nothing").string(), "nothing", 1);
  // Issue 16: a variant's name is a folder under --out, never a path out of it.
  for (const char* name : {".", "..", "../x", "a/b", ".hidden"})
    expect(std::string("--uv ") + name + "=" + (seq / "iuv").string(), "it names a folder", 2);
  CHECK_FALSE(fs::exists(dir / "render"));
  CHECK_FALSE(fs::exists(dir / "x"));
  fs::create_directories(dir / "renders");
  expect("--renders r=" + (dir / "renders").string(), "renders", 1);
  expect("--uv a=" + (seq / "iuv").string() + " --video " + (dir / "v.gif").string(), "give an .mp4", 2);
  CHECK_FALSE(fs::exists(dir / "out"));
}

TEST_CASE("tuv eval: the frame where a thread's run of frames begins is measured as in one pass", "[eval]") {
  const fs::path dir = freshDir("eval_runs");
  const fs::path seq = makeSynth(dir / "seq", 18, 64, 16);
  const fs::path gt = seq / "gt" / "iuv";
  const CommandResult r = runTuv("eval --frames " + (seq / "frames").string() + " --tile 16 --uv true=" + gt.string() +
                                 " --out " + (dir / "out").string());
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  // Frames 16 and 17 are the second run of 16 (frame 15 shown to it first): their tOF and T-diff
  // against the frame before, made here from the files the way eval reads them.
  const FrameSequence frames = FrameSequence::open(seq / "frames");
  WarpKernels warp(testDevice());
  auto input = [&](size_t i) {
    FrameInput in = loadFrameInput(frames, i, gt / ("frame" + std::to_string(i) + ".npy"), MaskOptions{}, false);
    in.uv.keepInside(in.mask);
    return in;
  };
  auto render = [&](size_t i) {
    return readImage(dir / "out" / "true" / "render" / ("frame" + std::to_string(i) + ".png"));
  };
  std::map<std::string, std::vector<std::string>> rows;
  std::istringstream csv(readFile(dir / "out" / "true" / "frames.csv"));
  for (std::string line; std::getline(csv, line);) {
    std::vector<std::string> cells;
    std::istringstream row(line);
    for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
    rows[cells[0]] = cells;
  }
  for (size_t i : {15, 16, 17}) {
    INFO("frame " << i);
    const FrameInput prev = input(i - 1), cur = input(i);
    const double tdiff = temporalDifference(prev.uv, cur.uv, render(i - 1), render(i), AtlasLayout::densePose(16)).mean;
    const double tof = flowDistance(tofFlow(render(i - 1), render(i)), tofFlow(toBgr8(prev.image), toBgr8(cur.image)));
    const std::vector<std::string>& row = rows.at("frame" + std::to_string(i));
    CHECK(std::stod(row[4]) == Approx(tof).epsilon(1e-5));
    CHECK(std::stod(row[5]) == Approx(tdiff).epsilon(1e-5));
  }
}
