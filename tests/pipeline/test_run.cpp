// tuv run: the pipeline in one resumable run folder, stage keys, the report, bad configs.
#include <catch2/catch.hpp>

#include <thread>

#include <nlohmann/json.hpp>

#include "host/core/errors.hpp"
#include "host/core/files.hpp"
#include "host/pipeline/run_pipeline.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
// A small generated run: 5 frames of 96 x 96, 32-texel tiles, a short optimization.
RunConfig smallRun(const fs::path& out) {
  RunConfig c;
  c.synth = true;
  c.synthParams.frames = 5;
  c.synthParams.width = c.synthParams.height = 96;
  c.tile = 32;
  c.optimize.params.steps = 20;
  c.out = out;
  c.quiet = true;
  return c;
}

std::map<std::string, std::string> statusOf(const RunResult& r) {
  std::map<std::string, std::string> m;
  for (const auto& s : r.stages) m[s.stage] = s.status;
  return m;
}
}  // namespace

namespace {
// On the finished run `dir`/run of `cfg`: an output damaged after its stage finished (a full disk,
// a copy cut short) is made again; the stages after it keep theirs.
void checkDamagedOutputsMadeAgain(const fs::path& dir, const RunConfig& cfg) {
  const std::string extended2 = readFile(dir / "run" / "extend" / "frame2.npy");
  const std::string optimized1 = readFile(dir / "run" / "optimize" / "frame1.npy");
  fs::resize_file(dir / "run" / "extend" / "frame2.npy", 200);
  fs::resize_file(dir / "run" / "optimize" / "frame1.npy", 0);
  const auto mended = statusOf(runPipeline(cfg));
  CHECK(mended.at("masks") == "up to date");
  CHECK(mended.at("extend") == "resumed");
  CHECK(mended.at("optimize") == "resumed");
  for (const char* s : {"relocate", "render", "eval"}) CHECK(mended.at(s) == "up to date");
  CHECK(readFile(dir / "run" / "extend" / "frame2.npy") == extended2);
  CHECK(readFile(dir / "run" / "optimize" / "frame1.npy") == optimized1);
}

// On the finished run `dir`/run of `cfg`: refused and racing reruns leave every finished stage as
// it was, and a rerun stopped in a stage leaves the finished outputs aside for the first values.
void checkFinishedStagesKept(const fs::path& dir, const RunConfig& cfg) {
  // Issue 39, 3: a rerun refused by a stage (a reference frame the input lacks) leaves every
  // finished stage as it was.
  const auto finished = allFiles(dir / "run");
  RunConfig refused = cfg;
  setRunConfigValue("relocate.reference=frame99", refused);
  CHECK_THROWS_AS(runPipeline(refused), UsageError);
  CHECK(allFiles(dir / "run") == finished);
  // Issue 39, 6: a stage another run is writing now (this process holds its writers' lock, as
  // each run of it does) is not replaced by a run with other parameters; the run left as it was.
  {
    const FileLock writer(dir / "run" / ".optimize.writers.lock", FileLock::Mode::Shared);
    RunConfig racing = cfg;
    setRunConfigValue("optimize.steps=12", racing);
    CHECK_THROWS_WITH(runPipeline(racing), Catch::Contains("optimize: another `tuv run` is writing it now"));
    CHECK(allFiles(dir / "run") == finished);
  }
  // A rerun with other values stopped in a stage (killed) leaves the finished outputs aside; the
  // first values take them back rather than making them again.
  fs::rename(dir / "run" / "optimize", dir / "run" / ".optimize.replaced");
  fs::create_directories(dir / "run" / "optimize");
  writeFileAtomic(dir / "run" / "optimize" / "stage.json", R"({"key": "0123456789abcdef", "complete": false})");
  const auto takenBack = statusOf(runPipeline(cfg));
  for (const char* s : {"optimize", "relocate", "render", "eval"}) CHECK(takenBack.at(s) == "up to date");
  CHECK(allFiles(dir / "run") == finished);
  CHECK_FALSE(fs::exists(dir / "run" / ".optimize.replaced"));
}
}  // namespace

TEST_CASE("tuv run: every stage, then nothing to redo, and a changed parameter redoes its stage and the later ones",
          "[run]") {
  const fs::path dir = freshDir("run_keys");
  RunConfig cfg = smallRun(dir / "run");
  const RunResult first = runPipeline(cfg);
  REQUIRE(first.stages.size() == 7);
  for (const auto& s : first.stages) CHECK(s.status == "done");
  // The masks every stage used, kept for people to check (the synthetic frames' alpha).
  CHECK(fs::exists(dir / "run" / "masks" / "frame0.png"));
  CHECK(fs::exists(dir / "run" / "masks" / "contact_sheet.png"));
  CHECK_THAT(first.table, Catch::Contains("| relocated |") && Catch::Contains("| true |"));
  for (const char* f :
       {"metrics.md", "metrics.json", "contact_raw.png", "contact_relocated.png", "side_by_side.mp4", "loss.png"})
    CHECK(fs::exists(dir / "run" / "report" / f));
  CHECK(fs::exists(dir / "run" / "render" / "final.mp4"));

  const RunResult again = runPipeline(cfg);
  for (const auto& s : again.stages) CHECK(s.status == "up to date");
  CHECK(again.table == first.table);

  checkDamagedOutputsMadeAgain(dir, cfg);

  const auto extendTime = fs::last_write_time(dir / "run" / "extend" / "frame0.npy");
  const std::string extended = readFile(dir / "run" / "extend" / "frame0.npy");
  setRunConfigValue("optimize.steps=10", cfg);
  const auto changed = statusOf(runPipeline(cfg));
  CHECK(changed.at("synth") == "up to date");
  CHECK(changed.at("masks") == "up to date");
  CHECK(changed.at("extend") == "up to date");
  for (const char* s : {"optimize", "relocate", "render", "eval"}) CHECK(changed.at(s) == "done");
  CHECK(fs::last_write_time(dir / "run" / "extend" / "frame0.npy") == extendTime);
  CHECK(readFile(dir / "run" / "extend" / "frame0.npy") == extended);

  // An interrupted stage resumes: its frames already there are kept.
  nlohmann::json state = nlohmann::json::parse(readFile(dir / "run" / "relocate" / "stage.json"));
  state["complete"] = false;
  writeFileAtomic(dir / "run" / "relocate" / "stage.json", state.dump());
  fs::remove(dir / "run" / "relocate" / "frame4.npy");
  const auto resumed = statusOf(runPipeline(cfg));
  CHECK(resumed.at("optimize") == "up to date");
  CHECK(resumed.at("relocate") == "resumed");
  CHECK(fs::exists(dir / "run" / "relocate" / "frame4.npy"));

  checkFinishedStagesKept(dir, cfg);

  // --from needs the stages before it done with these parameters; --until stops early.
  RunConfig other = cfg;
  setRunConfigValue("extend.window=30", other);
  CHECK_THROWS_AS(runPipeline(other, "optimize"), UsageError);
  const RunResult until = runPipeline(other, "", "extend");
  CHECK(until.stages.size() == 3);
  CHECK(statusOf(until).at("extend") == "done");
}

TEST_CASE("tuv run --shard: each shard does its frames up to optimize, an unsharded run finishes", "[run][scheduler]") {
  const fs::path dir = freshDir("run_shards");
  RunConfig cfg = smallRun(dir / "run");
  cfg.synthParams.frames = 6;
  for (int i = 0; i < 2; ++i) {
    cfg.shard = Shard::parse(std::to_string(i) + "/2");
    const auto s = statusOf(runPipeline(cfg));
    CHECK(s.at("relocate") == "waiting for other shards");
    CHECK(s.count("render") == 0);
  }
  for (int t = 0; t < 6; ++t) CHECK(fs::exists(dir / "run" / "optimize" / ("frame" + std::to_string(t) + ".npy")));
  cfg.shard = Shard{};
  const auto s = statusOf(runPipeline(cfg));
  CHECK(s.at("optimize") == "resumed");
  CHECK(s.at("eval") == "done");
}

TEST_CASE("tuv run --shard: shards started together on a fresh folder share its stages", "[run][scheduler]") {
  // They take turns at each stage's folder: none clears what another began, one makes the
  // synthetic input for both.
  const fs::path dir = freshDir("run_shards_together");
  testDevice();  // OpenCL set up before the threads (shards are processes in real use)
  std::vector<std::map<std::string, std::string>> status(2);
  std::vector<std::string> errors(2);
  std::vector<std::thread> shards;
  for (int i = 0; i < 2; ++i)
    shards.emplace_back([&, i] {
      RunConfig cfg = smallRun(dir / "run");
      cfg.synthParams.frames = 6;
      cfg.shard = Shard::parse(std::to_string(i) + "/2");
      try {
        status[i] = statusOf(runPipeline(cfg));
      } catch (const std::exception& e) {
        errors[i] = e.what();
      }
    });
  for (auto& t : shards) t.join();
  CHECK(errors[0] == "");
  CHECK(errors[1] == "");
  REQUIRE(status[0].size() == status[1].size());
  CHECK(status[0].at("synth") != status[1].at("synth"));  // one "done", the other "up to date"
  for (int i = 0; i < 2; ++i) CHECK(status[i].at("relocate") == "waiting for other shards");
  for (int t = 0; t < 6; ++t) CHECK(fs::exists(dir / "run" / "optimize" / ("frame" + std::to_string(t) + ".npy")));
  RunConfig cfg = smallRun(dir / "run");
  cfg.synthParams.frames = 6;
  const auto s = statusOf(runPipeline(cfg));
  CHECK(s.at("optimize") == "resumed");
  CHECK(s.at("eval") == "done");
}

TEST_CASE("tuv run: a bad config names the key or the path, and nothing starts", "[run][bad-input]") {
  const fs::path dir = freshDir("run_bad");
  auto expect = [&](const std::string& json, const std::string& what, const std::string& extra = "") {
    writeFileAtomic(dir / "run.json", json);
    const CommandResult r =
        runTuv("run --config " + (dir / "run.json").string() + " --out " + (dir / "out").string() + extra);
    INFO(r.output);
    CHECK(r.exitCode == 2);
    CHECK_THAT(r.output, Catch::StartsWith("tuv: error: ") && Catch::Contains(what));
    CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);  // one line
    CHECK_FALSE(fs::exists(dir / "out"));
  };
  expect(R"({"optimize": {"stepz": 10}})", "unknown key 'optimize.stepz'");
  expect(R"({"optimise": {"steps": 10}})", "unknown key 'optimise'");
  expect(R"({"optimize": {"steps": "many"}})", "optimize.steps must be an integer");
  expect(R"({"optimize": 3})", "'optimize' must be an object");
  expect(R"({"input": {"frames": "nowhere", "iuv": "nowhere_iuv"}})", "input.frames");
  expect(R"({"input": {"synth": true}, "relocate": {"flow": "lk"}})", "relocate.flow must be farneback or dis");
  expect(R"({"input": {"synth": true})", "not valid JSON");
  expect(R"({"input": {"synth": true}, "optimize": {"steps": 0}})", "optimize.steps must be 1..1000000, not 0");
  expect(R"({"input": {"synth": true, "background": "green"}})", "input.background must be");
  expect(R"({"input": {"frames": ".", "iuv": "."}})", "lies inside input.frames");  // would write among the frames
  expect(R"({"input": {"synth": true}})", "unknown key 'optimize.nope'", " --set optimize.nope=1");
  expect(R"({"input": {"synth": true}})", "--set optimize.rate must be a number, not 'fast'",
         " --set optimize.rate=fast");
}

TEST_CASE("the config reference lists every key with its type and default", "[run]") {
  const std::string ref = runConfigReference();
  for (const char* key : {"input.frames", "optimize.steps", "relocate.reference_check", "report.retexture"})
    CHECK_THAT(ref, Catch::Contains(key));
  CHECK_THAT(ref, Catch::Contains("an integer, default 300"));
}
