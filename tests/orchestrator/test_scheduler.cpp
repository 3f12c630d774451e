// The frame scheduler: frames split over two PoCL devices, a failing device, an interrupted run.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>
#include <atomic>
#include <csignal>
#include <mutex>
#include <thread>

#include "host/core/errors.hpp"
#include "host/io/finished_outputs.hpp"
#include "host/io/frames.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/orchestrator/scheduler.hpp"
#include "host/pipeline/render_job.hpp"
#include "host/pipeline/texture_job.hpp"
#include "host/synth/synth.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
// 40 frames of IUV and a texture to render them from.
fs::path makeSequence(const std::string& name, int frames = 40) {
  const fs::path dir = freshDir(name);
  SynthParams p;
  p.width = p.height = 96;
  p.tile = 24;
  const SynthScene scene(p);
  fs::create_directories(dir / "iuv");
  for (int f = 0; f < frames; ++f)
    writeIuvNpy(dir / "iuv" / ("frame" + std::to_string(f) + ".npy"), scene.frame(f).truth);
  writeTexture(dir / "texture.png", scene.texture());
  return dir;
}

RenderJob renderJob(const fs::path& dir, const std::string& out, const std::string& devices) {
  RenderJob job;
  job.iuv = dir / "iuv";
  job.texture = dir / "texture.png";
  job.out = dir / out;
  job.devices = devices;
  job.quiet = true;
  return job;
}

std::string bytesOf(const fs::path& p) { return readFile(p); }

struct Counter : FrameWorker {
  std::vector<std::atomic<int>>* counts;
  void process(size_t frame) override { ++(*counts)[frame]; }
};
}  // namespace

TEST_CASE("shards split the frames into disjoint blocks that cover them all", "[scheduler]") {
  CHECK(Shard::parse("1/4").select(10) == std::vector<size_t>{2, 3, 4});
  std::vector<int> seen(10, 0);
  for (int i = 0; i < 3; ++i)
    for (size_t f : Shard{i, 3}.select(10)) ++seen[f];
  CHECK(seen == std::vector<int>(10, 1));
  for (const char* bad : {"4/4", "-1/2", "1", "a/b", "1/0", "1/2x"}) CHECK_THROWS_AS(Shard::parse(bad), UsageError);
}

TEST_CASE("two devices process 40 frames, each exactly once", "[scheduler]") {
  REQUIRE(testDeviceCount() >= 2);
  std::vector<std::atomic<int>> counts(40);
  FrameScheduler scheduler(openDevices("all"), "test", true);
  std::vector<size_t> frames(40);
  for (size_t i = 0; i < 40; ++i) frames[i] = i;
  const RunSummary s = scheduler.run(frames, [&](Device&) {
    auto w = std::make_unique<Counter>();
    w->counts = &counts;
    return w;
  });
  for (auto& c : counts) CHECK(c == 1);
  CHECK(s.processed == 40);
  size_t total = 0;
  for (auto& [device, n] : s.framesPerDevice) total += n;
  CHECK(total == 40);

  // The same through `render`: 40 outputs, identical to a one-device run.
  const fs::path dir = makeSequence("two_devices");
  const JobReport two = renderSequence(renderJob(dir, "two", "all"));
  const JobReport one = renderSequence(renderJob(dir, "one", "0"));
  CHECK(two.run.processed == 40);
  REQUIRE(two.outputs.size() == 40);
  for (size_t i = 0; i < 40; ++i) CHECK(bytesOf(two.outputs[i]) == bytesOf(one.outputs[i]));
  // A rerun finds everything done.
  const JobReport again = renderSequence(renderJob(dir, "two", "all"));
  CHECK(again.run.processed == 0);
  CHECK(again.run.skipped == 40);
}

TEST_CASE("a device that fails has its frame requeued and is retired, and outputs equal a one-device run",
          "[scheduler]") {
  REQUIRE(testDeviceCount() >= 2);
  const fs::path dir = makeSequence("failing_device");
  const JobReport one = renderSequence(renderJob(dir, "one", "0"));
  setenv("TUV_TEST_FAIL_DEVICE", "1:3", 1);    // the second device dies on its 4th frame
  setenv("TUV_TEST_FRAME_DELAY_MS", "20", 1);  // slow frames: both devices get their share
  const JobReport failed = renderSequence(renderJob(dir, "failed", "all"));
  unsetenv("TUV_TEST_FAIL_DEVICE");
  unsetenv("TUV_TEST_FRAME_DELAY_MS");
  REQUIRE(failed.run.retired.size() == 1);
  CHECK_THAT(failed.run.retired[0], Catch::Contains("simulated device failure"));
  CHECK(failed.run.processed == 40);
  for (size_t i = 0; i < 40; ++i) {
    REQUIRE(fs::exists(failed.outputs[i]));
    CHECK(bytesOf(failed.outputs[i]) == bytesOf(one.outputs[i]));
  }
  // With both devices failing the run fails, saying so.
  setenv("TUV_TEST_FAIL_DEVICE", "0:0", 1);
  CHECK_THROWS_WITH(renderSequence(renderJob(dir, "dead", "0")), Catch::Contains("every device failed"));
  unsetenv("TUV_TEST_FAIL_DEVICE");
}

TEST_CASE("bad input stops the run at once instead of retiring devices", "[scheduler]") {
  const fs::path dir = makeSequence("bad_frame", 12);
  // Frame 7's IUV is cut short.
  const std::string good = readFile(dir / "iuv" / "frame7.npy");
  writeFileAtomic(dir / "iuv" / "frame7.npy", good.substr(0, 200));
  try {
    renderSequence(renderJob(dir, "out", "all"));
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK_THAT(e.what(), Catch::Contains("frame7.npy") && Catch::Contains("truncated"));
  }
  CHECK_FALSE(fs::exists(dir / "out" / "frame7.png"));
}

TEST_CASE("a run killed half-way leaves no corrupt output, and a rerun completes it", "[scheduler]") {
  const fs::path dir = makeSequence("interrupted");
  const JobReport reference = renderSequence(renderJob(dir, "reference", "0"));
  const std::string args = "render --iuv " + (dir / "iuv").string() + " --texture " + (dir / "texture.png").string() +
                           " --out " + (dir / "out").string();
  const pid_t pid = fork();
  if (pid == 0) {
    setenv("TUV_TEST_FRAME_DELAY_MS", "40", 1);
    execl("/bin/sh", "sh", "-c", (std::string("exec ") + TUV_BINARY + " " + args + " 2>/dev/null").c_str(), nullptr);
    _exit(127);
  }
  // Kill it once some, not all, frames are there.
  size_t done = 0;
  for (int i = 0; i < 2000 && done < 8; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    done = 0;
    if (fs::exists(dir / "out"))
      for (const auto& e : fs::directory_iterator(dir / "out"))  // a temporary keeps the extension: not counted
        done += e.path().extension() == ".png" && e.path().filename().string().rfind(".tuv-tmp-", 0) != 0;
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  size_t survivors = 0;
  for (const auto& e : fs::directory_iterator(dir / "out")) {
    const std::string name = e.path().filename().string();
    if (name.rfind(".tuv-", 0) == 0) continue;  // an unfinished temporary, the flags record or its lock
    ++survivors;
    CHECK(bytesOf(e.path()) == bytesOf(dir / "reference" / name));  // complete, not half-written
  }
  INFO("outputs when killed: " << survivors);
  CHECK(survivors >= 8);
  CHECK(survivors < 40);

  // A frame killed between its last write and its record is made again (one per device at most).
  const FinishedOutputs finished(dir / "out");
  size_t recorded = 0;
  for (const auto& e : fs::directory_iterator(dir / "out")) recorded += finished.finished(e.path());
  CHECK(recorded + 2 >= survivors);
  CHECK(recorded <= survivors);

  const CommandResult rerun = runTuv(args);
  CHECK(rerun.exitCode == 0);
  CHECK_THAT(rerun.output, Catch::Contains(std::to_string(recorded) + " already there"));
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir / "out")) {
    const std::string name = e.path().filename().string();
    if (name.rfind(".tuv-", 0) == 0) continue;  // records, locks
    ++files;
    CHECK(bytesOf(e.path()) == bytesOf(dir / "reference" / e.path().filename()));
  }
  CHECK(files == 40);  // and no temporaries left behind
}

// Issue 39, 10: two PoCL `basic` devices running one kernel at once with different global sizes
// (two frames' bounding boxes) made PoCL 3.1 abort in pocl_release_dlhandle_cache (every run of
// this, after some 28 frames, before the per-device build define of Device::program).
TEST_CASE("two PoCL basic devices optimize a 60-frame sequence together, three times, as one device does",
          "[scheduler][runtime]") {
  const fs::path dir = freshDir("basic_basic");
  const fs::path run = dir / "run";
  const CommandResult made = runTuv("run --synth --out " + run.string() + " --until extend");
  INFO(made.output);
  REQUIRE(made.exitCode == 0);
  auto optimize = [&](const fs::path& out, const std::string& devices) {
    return runTuv("optimize --frames " + (run / "synth" / "frames").string() + " --iuv " + (run / "extend").string() +
                      " --masks " + (run / "masks").string() + " --steps 20 --devices " + devices + " --out " +
                      out.string(),
                  "POCL_DEVICES='basic basic'");
  };
  REQUIRE(optimize(dir / "one", "0").exitCode == 0);
  const std::vector<fs::path> frames = listIuvFiles(dir / "one");
  REQUIRE(frames.size() == 60);
  for (int attempt = 0; attempt < 3; ++attempt) {
    const fs::path out = dir / ("two-" + std::to_string(attempt));
    const CommandResult r = optimize(out, "0,1");
    INFO("attempt " << attempt << ": " << r.output);
    REQUIRE(r.exitCode == 0);
    for (const fs::path& f : frames) CHECK(readFile(out / f.filename()) == readFile(f));
  }
}
