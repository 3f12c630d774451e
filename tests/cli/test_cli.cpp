// The command line: help, usage errors (exit 2), bad input (exit 1), one line naming the file,
// and no partial output.
#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>

#include "host/core/files.hpp"
#include "host/io/frames.hpp"
#include "host/io/iuv_io.hpp"
#include "host/synth/synth.hpp"
#include "host/texture/texture.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
size_t lines(const std::string& s) {
  size_t n = 0;
  for (char c : s) n += c == '\n';
  return n + (!s.empty() && s.back() != '\n');
}

size_t filesIn(const fs::path& dir) {
  if (!fs::exists(dir)) return 0;
  size_t n = 0;
  // Outputs as claimOutputFolder counts them: not the flags record (.tuv-flags.json), its lock or a temporary.
  for (const auto& e : fs::recursive_directory_iterator(dir))
    n += e.is_regular_file() && e.path().filename().string().rfind(".tuv-", 0) != 0;
  return n;
}

// A 64 x 64 frame and its IUV, both fine.
fs::path makeInput(const std::string& name) {
  const fs::path dir = freshDir(name);
  SynthParams p;
  p.width = p.height = 64;
  p.tile = 16;
  const SynthScene scene(p);
  const SynthFrame f = scene.frame(0);
  fs::create_directories(dir / "frames");
  fs::create_directories(dir / "iuv");
  cv::imwrite((dir / "frames" / "frame0.png").string(),
              toBgr8(gatherReference(f.truth, scene.texture(), scene.atlas(), Sampling::Bilinear,
                                     Background{nullptr, cv::Scalar(1, 1, 1, 1)})));
  writeIuvPng(dir / "iuv" / "frame0_IUV.png", f.truth);
  writeTexture(dir / "texture.png", scene.texture());
  return dir;
}

void expectError(const CommandResult& r, int code, const std::vector<std::string>& mentions) {
  INFO(r.output);
  CHECK(r.exitCode == code);
  CHECK(lines(r.output) == 1);
  CHECK(r.output.rfind("tuv: error: ", 0) == 0);
  for (const auto& m : mentions) CHECK_THAT(r.output, Catch::Contains(m));
}
}  // namespace

TEST_CASE("every command has --help", "[cli]") {
  for (const char* cmd : {"", "devices", "texture", "render", "synth", "demo"}) {
    const CommandResult r = runTuv(std::string(cmd) + " --help");
    INFO(cmd);
    CHECK(r.exitCode == 0);
    CHECK_THAT(r.output, Catch::Contains("Usage"));
  }
  CHECK_THAT(runTuv("render --help").output, Catch::Contains("--keep-parts") && Catch::Contains("--background"));
}

TEST_CASE("tuv devices lists the PoCL devices", "[cli]") {
  const CommandResult r = runTuv("devices");
  CHECK(r.exitCode == 0);
  CHECK_THAT(r.output, Catch::Contains("index") && Catch::Contains("cpu") && Catch::Contains("OpenCL C"));
}

TEST_CASE("texture then render through the command line", "[cli]") {
  const fs::path dir = makeInput("cli_roundtrip");
  const std::string in = " --frames " + (dir / "frames").string() + " --iuv " + (dir / "iuv").string();
  CommandResult r = runTuv("texture" + in + " --tile 16 --out " + (dir / "atlases").string() + " --json " +
                           (dir / "tex.json").string());
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  CHECK(fs::exists(dir / "atlases" / "frame0.png"));
  CHECK_THAT(readFile(dir / "tex.json"), Catch::Contains("atlas_coverage"));
  r = runTuv("render --iuv " + (dir / "iuv").string() + " --texture " + (dir / "atlases" / "frame0.png").string() +
             " --out " + (dir / "video.mp4").string() + " --frames " + (dir / "frames").string() +
             " --keep-parts head,hands");
  REQUIRE(r.exitCode == 0);
  CHECK(fs::file_size(dir / "video.mp4") > 0);
  CHECK(fs::exists(dir / "video_frames" / "frame0.png"));
}

TEST_CASE("bad input: one line naming the file and the problem, exit 1, no output", "[cli][bad-input]") {
  const fs::path dir = makeInput("cli_bad");
  const std::string frames = (dir / "frames").string(), iuv = (dir / "iuv").string();
  const fs::path out = dir / "out";

  // A missing file.
  expectError(runTuv("render --iuv " + (dir / "nope").string() + " --texture " + (dir / "texture.png").string() +
                     " --out " + out.string()),
              1, {(dir / "nope").string(), "no such file"});
  expectError(runTuv("render --iuv " + iuv + " --texture " + (dir / "missing.png").string() + " --out " + out.string()),
              1, {"missing.png", "no such file"});

  // A truncated PNG frame.
  fs::create_directories(dir / "cut");
  const std::string png = readFile(dir / "frames" / "frame0.png");
  writeFileAtomic(dir / "cut" / "frame0.png", png.substr(0, png.size() / 2));
  expectError(
      runTuv("texture --frames " + (dir / "cut").string() + " --iuv " + iuv + " --tile 16 --out " + out.string()), 1,
      {"cut/frame0.png", "truncated"});
  CHECK(filesIn(out) == 0);

  // An IUV whose size differs from its frame.
  fs::create_directories(dir / "small");
  writeIuvPng(dir / "small" / "frame0_IUV.png", UvMap(32, 32));
  expectError(
      runTuv("texture --frames " + frames + " --iuv " + (dir / "small").string() + " --tile 16 --out " + out.string()),
      1, {"small/frame0_IUV.png", "32x32", "64x64"});
  CHECK(filesIn(out) == 0);

  // A part index above 24.
  fs::create_directories(dir / "part");
  cv::Mat iuv25(64, 64, CV_8UC3, cv::Scalar(25, 10, 10));
  cv::imwrite((dir / "part" / "frame0_IUV.png").string(), iuv25);
  expectError(
      runTuv("texture --frames " + frames + " --iuv " + (dir / "part").string() + " --tile 16 --out " + out.string()),
      1, {"part/frame0_IUV.png", "above 24"});
  CHECK(filesIn(out) == 0);

  // An empty folder.
  fs::create_directories(dir / "empty");
  expectError(runTuv("texture --frames " + (dir / "empty").string() + " --iuv " + iuv + " --out " + out.string()), 1,
              {"empty", "holds no frames"});
  // A texture that is not an atlas.
  cv::imwrite((dir / "odd.png").string(), cv::Mat(10, 30, CV_8UC3, cv::Scalar::all(0)));
  expectError(runTuv("render --iuv " + iuv + " --texture " + (dir / "odd.png").string() + " --out " + out.string()), 1,
              {"odd.png", "4N x 6N"});
  CHECK(filesIn(out) == 0);
}

TEST_CASE("usage errors exit 2 with one line", "[cli][bad-input]") {
  const fs::path dir = makeInput("cli_usage");
  const std::string render = "render --iuv " + (dir / "iuv").string() + " --texture " + (dir / "texture.png").string() +
                             " --out " + (dir / "out").string();
  expectError(runTuv(render + " --devices radeon"), 2, {"radeon", "selects no device"});
  expectError(runTuv(render + " --devices 7"), 2, {"no device 7"});
  expectError(runTuv(render + " --shard 3/2"), 2, {"--shard"});
  expectError(runTuv(render + " --sampling cubic"), 2, {"--sampling"});
  expectError(runTuv(render + " --keep-parts tail"), 2, {"tail"});
  expectError(runTuv(render + " --background frames"), 2, {"--frames"});
  expectError(runTuv(render + " --no-such-flag"), 2, {"no-such-flag"});
  expectError(runTuv("texture --iuv x"), 2, {"--frames"});
  expectError(runTuv(""), 2, {});
  expectError(runTuv(render, "TUV_DEVICES=gpu"), 2, {"gpu", "selects no device"});
  CHECK(filesIn(dir / "out") == 0);
}

TEST_CASE("an output that is, lies inside or holds an input is refused, and nothing is written", "[cli][bad-input]") {
  // Issue 39, 2: `tuv masks --frames D --out D` replaced the frames with masks; `tuv tryon --out` its
  // --iuv folder wrote frames among the IUV maps.
  const fs::path dir = makeInput("cli_overwrite");
  const std::string frames = (dir / "frames").string(), iuv = (dir / "iuv").string(),
                    texture = (dir / "texture.png").string();
  fs::create_directory_symlink(dir / "frames", dir / "alias");  // another name for the frames
  const auto before = allFiles(dir);
  const std::string model = " --model " + (dir / "model").string();  // refused before it is read
  for (const auto& [args, says] : std::vector<std::pair<std::string, std::string>>{
           {"masks --frames " + frames + " --iuv " + iuv + " --out " + frames, " is --frames "},
           {"masks --frames " + frames + " --iuv " + iuv + " --out " + (dir / "alias").string(), " is --frames "},
           {"tryon" + model + " --iuv " + iuv + " --texture " + texture + " --out " + iuv, " is --iuv "},
           {"infer" + model + " --iuv " + iuv + " --out " + iuv + "/p", " lies inside --iuv "},
           {"texture --frames " + frames + " --iuv " + iuv + " --tile 16 --out " + dir.string(), " holds --frames "},
           {"texture --frames " + frames + " --iuv " + iuv + " --tile 16 --out " + (dir / "t").string() + " --json " +
                frames + "/frame0.png",
            "--json "},
           {"extend --frames " + frames + " --iuv " + iuv + " --out " + frames + "/e", " lies inside --frames "},
           {"render --iuv " + iuv + " --texture " + texture + " --out " + iuv + "/v.mp4", " lies inside --iuv "},
           {"eval --frames " + frames + " --uv raw=" + iuv + " --out " + iuv, " is --uv "},
           {"run --frames " + frames + " --iuv " + iuv + " --out " + dir.string(), " holds --frames "},
           {"train --run " + dir.string() + " --out " + dir.string(), " is --run "},
           {"import densepose " + (dir / "dump.pkl").string() + " --frames " + frames + " --out " + frames,
            " is --frames "},
           // tryon writes P^g beside its --out: <out>_uv.
           {"tryon" + model + " --iuv " + (dir / "t_uv").string() + " --texture " + texture + " --out " +
                (dir / "t.mp4").string(),
            " is --iuv "}}) {
    const CommandResult r = runTuv(args);
    expectError(r, 2, {says, "would overwrite"});
    CHECK(allFiles(dir) == before);
  }
  // A number is no path: `tuv synth --frames 2` in the folder it writes.
  const CommandResult counted = runShell("cd " + (dir / "synth").string() + " 2>/dev/null || mkdir -p " +
                                         (dir / "synth").string() + " && cd " + (dir / "synth").string() + " && " +
                                         TUV_BINARY + " synth --frames 2 --width 64 --height 64 --tile 8 --out .");
  INFO(counted.output);
  CHECK(counted.exitCode == 0);
}

namespace {
// `command` (tuv optimize without --out) into folders under `dir` whose record holds no flags.
void checkEmptyFolderTakesFlags(const fs::path& dir, const std::string& command) {
  // A folder that holds nothing yet takes the new flags.
  const fs::path empty = dir / "empty";
  fs::create_directories(empty / "loss");
  writeFileAtomic(empty / ".tuv-flags.json", "{\"command\": \"optimize\", \"flags\": {}}");
  CHECK(runTuv(command + " --out " + empty.string() + " --steps 2").exitCode == 0);

  // Unless its writer is still at it (issue 39, 6: two writers with other flags into one folder
  // both went on, mixing their frames). This process plays that writer, holding the lock each
  // writer holds; the other's record is there, no frame yet.
  const fs::path busy = dir / "busy";
  fs::create_directories(busy);
  const std::string busyArgs = command + " --out " + busy.string();
  writeFileAtomic(busy / ".tuv-flags.json", "{\"command\": \"optimize\", \"flags\": {}}");
  {
    const FileLock writer(busy / ".tuv-writers.lock", FileLock::Mode::Shared);
    const CommandResult raced = runTuv(busyArgs + " --steps 2");
    CHECK(raced.exitCode == 2);
    CHECK_THAT(raced.output, Catch::Contains("another `tuv optimize` is writing into it now"));
    CHECK(filesIn(busy) == 0);
    CHECK(readFile(busy / ".tuv-flags.json") == "{\"command\": \"optimize\", \"flags\": {}}");
  }
  CHECK(runTuv(busyArgs + " --steps 2").exitCode == 0);  // once it has gone
}
}  // namespace

TEST_CASE("a standalone stage's output folder refuses a rerun with other flags", "[cli][bad-input]") {
  // The stages resume by keeping the frames already in OUT: with other flags, new frames would
  // sit beside ones made the old way.
  const fs::path dir = freshDir("output_record");
  makeSynth(dir / "seq", 3, 64, 32);
  const std::string out = (dir / "out").string();
  const std::string base = "optimize --frames " + (dir / "seq" / "frames").string() + " --iuv " +
                           (dir / "seq" / "iuv").string() + " --tile 32 --out " + out;
  const CommandResult first = runTuv(base + " --steps 2");
  REQUIRE(first.exitCode == 0);
  CHECK(fs::exists(dir / "out" / ".tuv-flags.json"));
  const size_t made = filesIn(dir / "out");

  // The same flags (another device choice, a summary file) resume.
  const CommandResult again = runTuv(base + " --steps 2 --devices 0 --json " + (dir / "summary.json").string());
  CHECK(again.exitCode == 0);
  CHECK_THAT(again.output, Catch::Contains("already there"));
  CHECK(runTuv(base + " --steps 2 --rate 0.050").exitCode == 0);  // the default 0.05, written otherwise
  // The same folder given another way (relative to another working folder) is the same flag.
  const CommandResult relative = runTuv("optimize --frames frames --iuv iuv --tile 32 --steps 2 --out " + out,
                                        "cd " + (dir / "seq").string() + " &&");
  CHECK(relative.exitCode == 0);

  // Other flags, or another command: one line naming the folder and what differs, exit 2,
  // nothing written.
  const CommandResult steps = runTuv(base + " --steps 3");
  INFO(steps.output);
  CHECK(steps.exitCode == 2);
  CHECK_THAT(steps.output, Catch::StartsWith("tuv: error: " + out + ": made with --steps 2 (now 3)"));
  const CommandResult tolerance = runTuv(base + " --steps 2 --tolerance 0.01");
  CHECK(tolerance.exitCode == 2);
  CHECK_THAT(tolerance.output, Catch::Contains("--tolerance 0 (now 0.01)"));
  CHECK(runTuv(base + " --steps 2 --plot").exitCode == 0);  // extra pictures change no frame
  const CommandResult extend = runTuv("extend --frames " + (dir / "seq" / "frames").string() + " --iuv " +
                                      (dir / "seq" / "iuv").string() + " --out " + out);
  CHECK(extend.exitCode == 2);
  CHECK_THAT(extend.output, Catch::Contains("made by `tuv optimize`, not `tuv extend`"));
  CHECK(filesIn(dir / "out") == made);

  // A record made by an older tuv lacks the flags added since: at their defaults they match
  // (the older behaviour), given otherwise they differ.
  nlohmann::json old = nlohmann::json::parse(readFile(dir / "out" / ".tuv-flags.json"));
  REQUIRE(old["flags"].contains("--loss-every"));
  old["flags"].erase("--loss-every");
  writeFileAtomic(dir / "out" / ".tuv-flags.json", old.dump(2));
  CHECK(runTuv(base + " --steps 2").exitCode == 0);
  const CommandResult added = runTuv(base + " --steps 2 --loss-every 5");
  CHECK(added.exitCode == 2);
  CHECK_THAT(added.output, Catch::Contains("--loss-every (not given) (now 5)"));

  checkEmptyFolderTakesFlags(dir, base.substr(0, base.find(" --out ")));

  // A damaged record is bad input, named.
  writeFileAtomic(dir / "out" / ".tuv-flags.json", "{ not json");
  const CommandResult damaged = runTuv(base + " --steps 2");
  CHECK(damaged.exitCode == 1);
  CHECK_THAT(damaged.output, Catch::Contains(".tuv-flags.json: not a record"));
}

TEST_CASE("a rerun over an input replaced at the same path is refused, not taken for done", "[cli][bad-input]") {
  // Issue 39, 7: inputs kept by path alone, a texture or IUV map replaced since gave "already
  // there". Now the record holds each input's names, sizes and contents' CRC-32s.
  const fs::path dir = freshDir("input_changed");
  makeSynth(dir / "seq", 3, 64, 32);
  const fs::path iuv = dir / "seq" / "iuv", texture = dir / "texture.png", out = dir / "out";
  REQUIRE(runTuv("texture --frames " + (dir / "seq" / "frames").string() + " --iuv " + iuv.string() +
                 " --tile 32 --frame 0 --out " + texture.string())
              .exitCode == 0);
  const std::string render =
      "render --iuv " + iuv.string() + " --texture " + texture.string() + " --out " + out.string();
  REQUIRE(runTuv(render).exitCode == 0);
  CHECK_THAT(runTuv(render).output, Catch::Contains("already there"));
  const std::string rendered = readFile(out / "frame0.png");

  // The same bytes written again (the command before it rerun): the same input, still done.
  const std::string picture = readFile(texture);
  fs::remove(texture);
  writeFileAtomic(texture, picture);
  CHECK_THAT(runTuv(render).output, Catch::Contains("already there"));

  // Another picture at the texture's path.
  cv::Mat other = cv::imread(texture.string(), cv::IMREAD_UNCHANGED);
  REQUIRE(!other.empty());
  other = cv::Scalar::all(255) - other;
  cv::imwrite(texture.string(), other);
  const CommandResult retextured = runTuv(render);
  CHECK(retextured.exitCode == 2);
  CHECK_THAT(retextured.output, Catch::Contains("made from --texture as it was then, which has changed since"));
  CHECK(readFile(out / "frame0.png") == rendered);

  // An IUV map replaced by one of the same size and time but other contents is seen too: maps as
  // .npy, one float changed in place.
  const fs::path npy = dir / "npy", out2 = dir / "out2";
  makeOutputFolder(npy);
  for (const fs::path& png : listIuvFiles(iuv)) writeIuvNpy(npy / (frameKey(png) + ".npy"), readIuv(png));
  const std::string renderNpy =
      "render --iuv " + npy.string() + " --texture " + texture.string() + " --out " + out2.string();
  REQUIRE(runTuv(renderNpy).exitCode == 0);
  const fs::path map = listIuvFiles(npy).front();
  const auto when = fs::last_write_time(map);
  std::string bytes = readFile(map);
  bytes[bytes.size() - 2] ^= 1;
  writeFileAtomic(map, bytes);
  fs::last_write_time(map, when);
  const CommandResult remapped = runTuv(renderNpy);
  CHECK(remapped.exitCode == 2);
  CHECK_THAT(remapped.output, Catch::Contains("made from --iuv as it was then"));
}
