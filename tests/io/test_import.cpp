// `tuv import densepose` (host/pipeline/import_job.hpp, host/io/densepose_dump.hpp) on dumps in
// detectron2's structure made without detectron2 (tests/data/make_densepose_dumps.py, with
// Debian's python3-torch): the full-frame maps exactly as expected for one and several persons,
// boxes across the border, images with no detection; pickles that would run a command or hold
// another class refused with the command not run; the UBC clip's IUVs through a dump and back.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "host/core/files.hpp"
#include "host/io/densepose_dump.hpp"
#include "host/io/frames.hpp"
#include "host/io/iuv_io.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

namespace {
const fs::path kDumpMaker = fs::path(TUV_SOURCE_DIR) / "tests" / "data" / "make_densepose_dumps.py";

// Runs the dump maker with Debian's Python (torch makes the pickles as detectron2 does).
void makeDumps(const std::string& args) {
  const CommandResult r = runShell("/usr/bin/python3 " + kDumpMaker.string() + " " + args + " 2>&1");
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
}

bool sameMap(const UvMap& a, const UvMap& b) {
  return a.size() == b.size() && cv::countNonZero(a.part != b.part) == 0 &&
         cv::countNonZero(a.uv.reshape(1) != b.uv.reshape(1)) == 0;
}
}  // namespace

TEST_CASE("tuv import densepose: each frame's IUV is the picked detection pasted at its box, clipped", "[import]") {
  const fs::path dir = freshDir("import_cases");
  makeDumps((dir / "dumps").string());
  const nlohmann::json manifest = nlohmann::json::parse(readFile(dir / "dumps" / "manifest.json"));
  size_t compared = 0, filled = 0;
  for (const auto& c : manifest.at("cases")) {
    const fs::path dump = c.at("dump").get<std::string>();
    const fs::path frames = dir / ("frames-" + dump.stem().string());
    makeOutputFolder(frames);
    for (const auto& name : c.at("frames"))
      cv::imwrite((frames / (name.get<std::string>() + ".png")).string(),
                  cv::Mat(c.at("height").get<int>(), c.at("width").get<int>(), CV_8UC3, cv::Scalar(90, 120, 150)));
    for (const auto& [person, expected] : c.at("expected").items()) {
      const fs::path out = dir / ("out-" + dump.stem().string() + "-" + person);
      const CommandResult r = runTuv("import densepose " + dump.string() + " --frames " + frames.string() +
                                     " --person " + person + " --png --out " + out.string() + " 2>&1");
      INFO(dump.filename().string() << " --person " << person << ": " << r.output);
      REQUIRE(r.exitCode == 0);
      for (const auto& name : c.at("frames")) {
        const std::string frame = name.get<std::string>();
        const UvMap want = readIuvNpy(fs::path(expected.get<std::string>()) / (frame + ".npy"));
        const UvMap got = readIuvNpy(out / (frame + ".npy"));
        INFO("frame " << frame);
        CHECK(sameMap(got, want));
        // The PNG is the same map at 8 bits (B = I, G = U 255, R = V 255).
        const UvMap png = readIuv(out / "png" / (frame + "_IUV.png"));
        CHECK(cv::countNonZero(png.part != want.part) == 0);
        CHECK(maxAbsDiff(png.uv, want.uv) <= 0.5 / 255 + 1e-6);
        ++compared;
        filled += want.validCount() > 0;
      }
      // Frames with no detection are named in a warning.
      if (dump.stem() == "one") CHECK_THAT(r.output, Catch::Contains("no detection (a3)"));
    }
  }
  CHECK(compared == 4 * (1 + 1 + 4));  // one, legacy (plain pickle), several x 4 choices
  CHECK(filled > 12);
}

TEST_CASE("tuv import densepose: a pickle that runs a command, another class, or no dump is refused in one line",
          "[import][bad-input]") {
  const fs::path dir = freshDir("import_refused");
  makeDumps((dir / "dumps").string());
  const nlohmann::json manifest = nlohmann::json::parse(readFile(dir / "dumps" / "manifest.json"));
  const fs::path frames = dir / "frames";
  makeOutputFolder(frames);
  cv::imwrite((frames / "a0.png").string(), cv::Mat(30, 40, CV_8UC3, cv::Scalar(0, 0, 0)));
  auto refused = [&](const fs::path& dump, const std::string& why, const std::string& extra = "",
                     const std::string& env = "") {
    const fs::path out = dir / ("out-" + dump.filename().string());
    const CommandResult r = runTuv(
        "import densepose " + dump.string() + " --frames " + frames.string() + extra + " --out " + out.string(), env);
    INFO(r.output);
    CHECK(r.exitCode != 0);
    CHECK_THAT(r.output, Catch::Contains(why));
    CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
    CHECK_FALSE(fs::exists(out));
  };
  const fs::path planted = manifest.at("planted").get<std::string>();
  refused(dir / "dumps" / "planted.pkl", "refusing to load class posix.system");        // torch.save
  refused(dir / "dumps" / "planted-plain.pkl", "refusing to load class posix.system");  // pickle.dump
  CHECK_FALSE(fs::exists(planted));                                                     // the command never ran
  refused(dir / "dumps" / "quantized.pkl", "DensePoseChartResultQuantized");
  writeFileAtomic(dir / "noise.pkl", std::string(300, '\x93'));
  refused(dir / "noise.pkl", "not a readable DensePose dump");
  refused(dir / "missing.pkl", "no such file");
  // Small files that claim large sizes or nest deeply (issue 39 item 4), read by a Python held to
  // 1.5 GiB of address space (more than resident memory): a size refused before it is allocated.
  const fs::path capped = dir / "python-capped";
  writeFileAtomic(capped, "#!/bin/sh\nexec prlimit --as=1610612736 /usr/bin/python3 \"$@\"\n");
  fs::permissions(capped, fs::perms::owner_all);
  const std::string cap = "TUV_PYTHON=" + capped.string();
  refused(dir / "dumps" / "expanded.pt", "a 30000 x 30000 tensor (6.7 GiB) where the storages hold", "", cap);
  refused(dir / "dumps" / "inflated.pt", "is compressed (", "", cap);  // torch.save stores its members
  refused(dir / "dumps" / "corrupt.pt", "is compressed (", "", cap);
  refused(dir / "dumps" / "deep.pkl", "a storage that holds a _load_from_bytes", "", cap);
  refused(dir / "dumps" / "empty-chart.pt", "detection 0: an empty 0 x 0 chart", "", cap);
  refused(dir / "dumps" / "one.pt", "KiB of memory allowed by TUV_MEMORY_LIMIT", "", "TUV_MEMORY_LIMIT=10K");
  // A dump of other frames, and a --person that is none of the choices.
  refused(dir / "dumps" / "several.pt", "no entry for frame a0");
  refused(dir / "dumps" / "one.pt", "--person", " --person tallest");
  // No interpreter for the reader: named, with what to install.
  const CommandResult noPython = runTuv("import densepose " + (dir / "dumps" / "one.pt").string() + " --frames " +
                                            frames.string() + " --out " + (dir / "out-nopython").string(),
                                        "TUV_PYTHON=/nonexistent/python3");
  CHECK(noPython.exitCode != 0);
  CHECK_THAT(noPython.output, Catch::Contains("cannot run /nonexistent/python3") && Catch::Contains("python3-numpy"));
  CHECK_FALSE(fs::exists(dir / "out-nopython"));
  // A run without a dump has no import stage to stop at.
  const CommandResult until = runTuv("run --frames " + frames.string() + " --iuv " + frames.string() + " --out " +
                                     (dir / "run-until").string() + " --until import");
  CHECK(until.exitCode == 2);
  CHECK_THAT(until.output, Catch::Contains("no import stage") && Catch::Contains("--densepose"));
  CHECK_FALSE(fs::exists(dir / "run-until"));
}

TEST_CASE("tuv import densepose: the UBC clip's IUVs through a dump come back identical, and tuv run agrees",
          "[import][data]") {
  TUV_REQUIRE_DATA(data);
  const fs::path dir = freshDir("import_ubc"), ubc = data / "ubc-fashion-1";
  const FrameSequence frames = FrameSequence::open(ubc / "frames");
  const std::vector<fs::path> pngs = pairIuvFiles(frames.names(), ubc / "iuv");
  makeOutputFolder(dir / "npy");
  for (size_t i = 0; i < frames.size(); ++i) writeIuvNpy(dir / "npy" / (frames.name(i) + ".npy"), readIuv(pngs[i]));
  makeDumps("--from-npy " + (dir / "npy").string() + " " + (dir / "ubc.pt").string());
  const CommandResult r = runTuv("import densepose " + (dir / "ubc.pt").string() + " --frames " +
                                 (ubc / "frames").string() + " --out " + (dir / "imported").string() + " 2>&1");
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  size_t differ = 0;
  for (size_t i = 0; i < frames.size(); ++i)
    differ += !sameMap(readIuvNpy(dir / "imported" / (frames.name(i) + ".npy")), readIuv(pngs[i]));
  CHECK(differ == 0);

  // tuv run from the dump (input.densepose) and from the PNGs, on six frames: the same table.
  makeOutputFolder(dir / "frames6");
  for (size_t i = 0; i < 6; ++i) fs::copy_file(frames.source(i), dir / "frames6" / (frames.name(i) + ".png"));
  const std::string run = "run --frames " + (dir / "frames6").string() + " --background white --set optimize.steps=20";
  const CommandResult fromPng = runTuv(run + " --iuv " + (ubc / "iuv").string() + " --out " + (dir / "png").string());
  const CommandResult fromDump =
      runTuv(run + " --densepose " + (dir / "ubc.pt").string() + " --out " + (dir / "dump").string());
  INFO(fromDump.output);
  REQUIRE(fromPng.exitCode == 0);
  REQUIRE(fromDump.exitCode == 0);  // the dump's other 365 entries are left out
  auto table = [](const fs::path& run) {
    const std::string md = readFile(run / "eval" / "eval.md");
    return md.substr(0, md.find("\n\n"));
  };
  CHECK(table(dir / "dump") == table(dir / "png"));
  CHECK_THAT(table(dir / "dump"), Catch::Contains("relocated"));
}

}  // namespace tuv::test
