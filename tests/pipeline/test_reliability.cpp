// Reliability (issue 16): outputs made with other flags, or damaged since, are never taken for
// done ones; bad input found on a device stops the run with its own line; divergence stops a frame.
#include <catch2/catch.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "host/core/files.hpp"
#include "host/io/iuv_io.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

TEST_CASE("tuv texture and tuv render refuse a folder their frames were made into with other flags",
          "[reliability][bad-input]") {
  const fs::path dir = freshDir("reliability_stale");
  const fs::path seq = makeSynth(dir / "seq", 2, 64, 16);
  const std::string in = "--frames " + (seq / "frames").string() + " --iuv " + (seq / "iuv").string();

  // Atlases: --tile 32, then --tile 64 into the same folder.
  REQUIRE(runTuv("texture " + in + " --tile 32 --out " + (dir / "atlases").string()).exitCode == 0);
  const CommandResult tile = runTuv("texture " + in + " --tile 64 --out " + (dir / "atlases").string());
  INFO(tile.output);
  CHECK(tile.exitCode == 2);
  CHECK_THAT(tile.output, Catch::Contains("--tile") && Catch::Contains("give another --out"));
  CHECK(runTuv("texture " + in + " --tile 32 --out " + (dir / "atlases").string()).exitCode == 0);  // the same: fine

  // Frames rendered through one atlas, then another.
  REQUIRE(runTuv("texture " + in + " --tile 32 --frame 0 --out " + (dir / "a.png").string()).exitCode == 0);
  REQUIRE(runTuv("texture " + in + " --tile 32 --frame 1 --out " + (dir / "b.png").string()).exitCode == 0);
  const std::string render = "render --iuv " + (seq / "iuv").string() + " --out " + (dir / "render").string();
  REQUIRE(runTuv(render + " --texture " + (dir / "a.png").string()).exitCode == 0);
  const CommandResult other = runTuv(render + " --texture " + (dir / "b.png").string());
  INFO(other.output);
  CHECK(other.exitCode == 2);
  CHECK_THAT(other.output, Catch::Contains("--texture"));
  const CommandResult again = runTuv(render + " --texture " + (dir / "a.png").string());
  CHECK(again.exitCode == 0);
  CHECK_THAT(again.output, Catch::Contains("nothing to do"));
}

TEST_CASE("bad input found on a device stops the run with its own line, not as a device failure",
          "[reliability][bad-input]") {
  const fs::path dir = freshDir("reliability_worker_input");
  const fs::path seq = makeSynth(dir / "seq", 2, 64, 16);
  cv::imwrite((dir / "square.png").string(), cv::Mat(40, 40, CV_8UC3, cv::Scalar::all(128)));  // one chart
  const CommandResult r = runTuv("render --iuv " + (seq / "iuv").string() + " --texture " +
                                 (dir / "square.png").string() + " --out " + (dir / "out").string());
  INFO(r.output);
  CHECK(r.exitCode == 1);
  CHECK_THAT(r.output, Catch::StartsWith("tuv: error: ") && Catch::Contains("square.png is an atlas of 1 tile"));
  CHECK_THAT(r.output, !Catch::Contains("retired") && !Catch::Contains("every device failed"));
  CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);

  const CommandResult purple =
      runTuv("render --iuv " + (seq / "iuv").string() + " --texture " + (dir / "square.png").string() +
             " --background purple --out " + (dir / "purple").string());
  INFO(purple.output);
  CHECK(purple.exitCode == 2);
  CHECK_THAT(purple.output, Catch::Contains("--background") && Catch::Contains("purple"));
  CHECK(std::count(purple.output.begin(), purple.output.end(), '\n') == 1);
  CHECK_FALSE(fs::exists(dir / "purple"));
}

TEST_CASE("tuv optimize: a loss that grows 100-fold stops the run naming the frame, nothing written",
          "[reliability][bad-input]") {
  const fs::path dir = freshDir("reliability_diverge");
  const fs::path seq = makeSynth(dir / "seq", 1, 64, 16);
  const std::string base = "optimize --frames " + (seq / "frames").string() + " --iuv " + (seq / "iuv").string() +
                           " --steps 40 --out " + (dir / "out").string();
  const CommandResult r = runTuv(base + " --rate 10000");  // in range, but far too large: 132k -> 20M here
  INFO(r.output);
  CHECK(r.exitCode == 2);
  CHECK_THAT(r.output, Catch::Contains("frame0 diverged") && Catch::Contains("--rate"));
  CHECK_FALSE(fs::exists(dir / "out" / "frame0.npy"));
  CHECK(runTuv(base + " --rate 0.05").exitCode == 0);  // the default converges
}

TEST_CASE("tuv extend, optimize and render make again the outputs damaged since they were written",
          "[reliability][bad-input]") {
  const fs::path dir = freshDir("reliability_damaged");
  const fs::path seq = makeSynth(dir / "seq", 3, 64, 16);
  const std::string in = "--frames " + (seq / "frames").string() + " --iuv " + (seq / "iuv").string();
  REQUIRE(runTuv("texture " + in + " --tile 16 --frame 0 --out " + (dir / "atlas.png").string()).exitCode == 0);
  const std::vector<std::pair<std::string, std::string>> commands{
      {"extend " + in + " --png --out " + (dir / "extend").string(), "extend"},
      {"optimize " + in + " --steps 10 --out " + (dir / "optimize").string(), "optimize"},
      {"render --iuv " + (seq / "iuv").string() + " --texture " + (dir / "atlas.png").string() + " --out " +
           (dir / "render").string(),
       "render"}};
  for (const auto& [command, folder] : commands) {
    INFO(command);
    REQUIRE(runTuv(command).exitCode == 0);
    const fs::path out = dir / folder;
    const std::string ext = folder == "render" ? ".png" : ".npy";
    const std::string first = readFile(out / ("frame0" + ext)), second = readFile(out / ("frame1" + ext));
    fs::resize_file(out / ("frame0" + ext), 10);  // truncated
    fs::resize_file(out / ("frame1" + ext), 0);   // emptied
    const CommandResult rerun = runTuv(command);
    INFO(rerun.output);
    CHECK(rerun.exitCode == 0);
    CHECK_THAT(rerun.output,
               Catch::Contains("frame0" + ext + ": damaged (10 bytes") && Catch::Contains("1 already there"));
    CHECK(readFile(out / ("frame0" + ext)) == first);
    CHECK(readFile(out / ("frame1" + ext)) == second);
  }
  // A companion output of a frame counts too: extend's picture of frame 2.
  const std::string picture = readFile(dir / "extend" / "png" / "frame2_IUV.png");
  fs::resize_file(dir / "extend" / "png" / "frame2_IUV.png", 33);
  const CommandResult rerun = runTuv(commands[0].first);
  CHECK_THAT(rerun.output, Catch::Contains("frame2_IUV.png: damaged") && Catch::Contains("2 already there"));
  CHECK(readFile(dir / "extend" / "png" / "frame2_IUV.png") == picture);
}

TEST_CASE("tuv run names the user's IUV file for a bad value in it, not the run's own file made from it",
          "[reliability][bad-input]") {
  const fs::path dir = freshDir("reliability_user_file");
  const fs::path seq = makeSynth(dir / "seq", 2, 64, 16);
  fs::create_directories(dir / "iuv");
  for (const char* name : {"frame0", "frame1"}) {
    UvMap uv = readIuv(seq / "gt" / "iuv" / (std::string(name) + ".npy"));
    if (std::string(name) == "frame1") {
      cv::Point inside;
      cv::minMaxLoc(uv.part, nullptr, nullptr, nullptr, &inside);
      uv.uv.at<cv::Vec2f>(inside) = cv::Vec2f(0.5f, 1.5f);  // outside [0, 1]
    }
    writeIuvNpy(dir / "iuv" / (std::string(name) + ".npy"), uv);
  }
  const CommandResult r = runTuv("run --frames " + (seq / "frames").string() + " --iuv " + (dir / "iuv").string() +
                                 " --set tile=16 --set optimize.steps=5 --out " + (dir / "run").string());
  INFO(r.output);
  CHECK(r.exitCode == 1);
  CHECK_THAT(r.output, Catch::Contains((dir / "iuv" / "frame1.npy").string() + ": UV (0.5") &&
                           Catch::Contains("is outside [0, 1]"));
  CHECK_THAT(r.output, !Catch::Contains("run/extend"));
}
