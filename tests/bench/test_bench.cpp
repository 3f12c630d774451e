// tuv bench (host/bench): the limit kernels against their C++ reference, the limits cache and
// the report's JSON (round trip, bad input), --compare's flagging, and the command itself.
#include <catch2/catch.hpp>

#include <cmath>

#include <nlohmann/json.hpp>

#include "host/bench/limits.hpp"
#include "host/bench/report.hpp"
#include "host/bench/uvopt_routine.hpp"
#include "host/bench/warp_routine.hpp"
#include "host/core/errors.hpp"
#include "host/core/files.hpp"
#include "host/runtime/tuning.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::bench;
using namespace tuv::test;

TEST_CASE("bench limit kernels: copy, triad and the FMA chains equal their C++ reference") {
  Device& device = testDevice();
  std::vector<float> b(1000), c(1000);
  for (size_t i = 0; i < b.size(); ++i) {
    b[i] = 0.001f * float(i) - 0.3f;
    c[i] = std::sin(float(i));
  }
  for (int width : {1, 16}) {
    const int chains = 3, iterations = 50;
    const size_t items = 37;
    const LimitKernelOutputs o = runLimitKernels(device, b, c, 0.75f, items, iterations, chains, width);
    for (size_t i = 0; i < b.size(); ++i) {
      REQUIRE(o.copy[i] == b[i]);
      REQUIRE(o.triad[i] == std::fma(0.75f, c[i], b[i]));
    }
    for (size_t id = 0; id < items; ++id) {
      float sum = 0;
      for (int k = 0; k < chains; ++k) {
        float x = float(id) * 1e-7f + float(k);
        for (int it = 0; it < iterations; ++it) x = std::fma(x, 0.9999f, 1e-4f);
        sum += (width == 1 ? 1 : 4) * x;  // the 16-lane sum adds four of its (equal) lanes
      }
      REQUIRE(o.fma[id] == Approx(sum).epsilon(1e-6));
    }
  }
}

TEST_CASE("bench limits: a cache entry round-trips, and a garbled, foreign or incomplete one is refused naming it") {
  const Limits l{21.5, 24.75, 330.25, 54.5};
  const Limits back = parseLimits(limitsJson(l, "dev A"), "dev A", "limits.json");
  CHECK(back.copyGBs == l.copyGBs);
  CHECK(back.triadGBs == l.triadGBs);
  CHECK(back.fmaGFlops == l.fmaGFlops);
  CHECK(back.scalarFmaGFlops == l.scalarFmaGFlops);
  CHECK(l.bandwidthGBs() == 24.75);
  auto refused = [](const std::string& text, const std::string& key) {
    try {
      parseLimits(text, key, "/cache/limits-1.json");
    } catch (const InputError& e) {
      return std::string(e.what()).rfind("/cache/limits-1.json: ", 0) == 0;
    }
    return false;
  };
  CHECK(refused("{\"key\": ", "dev A"));
  CHECK(refused(limitsJson(l, "dev A"), "dev B"));
  nlohmann::json j = nlohmann::json::parse(limitsJson(l, "dev A"));
  for (const char* field : {"copy_GBs", "triad_GBs", "fma_GFLOPs", "scalar_fma_GFLOPs"}) {
    nlohmann::json bad = j;
    bad[field] = -1.0;
    CHECK(refused(bad.dump(), "dev A"));
    bad.erase(field);
    CHECK(refused(bad.dump(), "dev A"));
  }
}

namespace {
BenchReport sampleReport(double gatherSeconds, double spread) {
  BenchReport r;
  r.created = "2026-12-17T00:00:00Z";
  r.hostCpu = "test CPU";
  r.hostThreads = 2;
  r.hostLimits = {20, 22, 300, 0};
  DeviceLimits d;
  d.info.name = "dev";
  d.info.platform = "plat";
  d.info.driver = "1.0";
  d.limits = {21, 24, 320, 50};
  r.devices = {d, d};
  Result base{"remap_cv/256x256", "remap_cv",  "256x256", "host", -1, {0.001, 0.02, 5, 3, 0.00098},
              {65536, 6e6, 2e6},  "bandwidth", 0.27,      "",     0,  ""};
  Result gather0{"gather/256x256",
                 "gather",
                 "256x256",
                 "dev",
                 0,
                 {gatherSeconds, spread, 5, 4, gatherSeconds},
                 {65536, 6e6, 3e6},
                 "bandwidth",
                 0.25,
                 "remap_cv/256x256",
                 0.001 / gatherSeconds,
                 ""};
  Result gather1 = gather0;
  gather1.deviceIndex = 1;
  gather1.timing.seconds = gather1.timing.fastest = 0.002;
  Result skipped{"uvopt_torch/256x256", "uvopt_torch", "256x256", "host", -1, {}, {}, "", 0, "", 0, "PyTorch missing"};
  Result part{"splat_resolve/256x256",
              "splat_resolve",
              "256x256",
              "dev",
              0,
              {0.0004, 0.01, 5, 1, 0.0004},
              {65536, 0, 0},
              "",
              0,
              "",
              0,
              "",
              "splat/256x256",
              0.125};
  r.results = {base, gather0, gather1, skipped, part};
  return r;
}
}  // namespace

TEST_CASE("bench report: the JSON round-trips, and a file that is not a report or has a bad field is refused") {
  const BenchReport r = sampleReport(0.0008, 0.05);
  const std::string text = reportJson(r);
  CHECK(reportJson(parseReport(text, "a.json")) == text);
  auto message = [](const std::string& bad) {
    try {
      parseReport(bad, "/runs/a.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  CHECK(message("not json") == "/runs/a.json: not JSON (a tuv bench --json report was expected)");
  CHECK(message("{\"schema\": \"other\"}") == "/runs/a.json: not a tuv bench report (schema tuv-bench/1)");
  const nlohmann::json j = nlohmann::json::parse(text);
  nlohmann::json bad = j;
  bad["results"][1]["seconds"] = "fast";
  CHECK(message(bad.dump()) == "/runs/a.json: \"seconds\" has the wrong type");
  bad = j;
  bad["results"][1]["spread"] = -0.5;
  CHECK(message(bad.dump()) == "/runs/a.json: \"spread\" is not a number >= 0");
  bad = j;
  bad["results"][2]["device_position"] = 7;
  CHECK(message(bad.dump()).find("names no device") != std::string::npos);
  bad = j;
  bad["devices"][0].erase("limits");
  CHECK(message(bad.dump()) == "/runs/a.json: a device has no \"limits\"");
}

TEST_CASE("bench compare: a kernel beyond the spread is flagged, one within it is not, matched by device position") {
  const BenchReport a = sampleReport(0.001, 0.02);
  SECTION("the same times: nothing flagged; the skipped case is left out") {
    const auto d = compareReports(a, a, 0.25).differences;
    REQUIRE(d.size() == 4);  // remap, gather on each device, splat_resolve
    for (const Difference& x : d) CHECK_FALSE(x.flagged);
  }
  SECTION("device 0's gather 2x slower: it alone is flagged") {
    const auto d = compareReports(a, sampleReport(0.002, 0.02), 0.25).differences;
    REQUIRE(d.size() == 4);
    CHECK_FALSE(d[0].flagged);
    CHECK(d[1].name == "gather/256x256");
    CHECK(d[1].device == "#0");
    CHECK(d[1].ratio == Approx(2.0));
    CHECK(d[1].flagged);
    CHECK_FALSE(d[2].flagged);  // device 1, the same time in both
    CHECK_FALSE(d[3].flagged);  // the part
  }
  SECTION("1.3x slower is within a spread of 0.2 (allowed 2 x (0.2 + 0.2)), beyond one of 0.02") {
    CHECK_FALSE(compareReports(sampleReport(0.001, 0.2), sampleReport(0.0013, 0.2), 0.25).differences[1].flagged);
    CHECK(compareReports(a, sampleReport(0.0013, 0.02), 0.25).differences[1].flagged);
    CHECK(compareReports(a, sampleReport(0.00075, 0.02), 0.25).differences[1].flagged);  // faster counts too
  }
  SECTION("the machine's drift, which the host baselines show, is divided out") {
    BenchReport slowerMachine = sampleReport(0.0013, 0.02);  // gather on device 0 1.3x ...
    for (Result& r : slowerMachine.results)                  // ... and so is everything else
      if (r.name != "gather/256x256" || r.deviceIndex != 0) {
        r.timing.seconds *= 1.3;
        r.timing.fastest *= 1.3;
      }
    const Comparison steady = compareReports(a, slowerMachine, 0.25);
    CHECK(steady.machine == Approx(1.3));
    CHECK(steady.baselines == 1);
    for (const Difference& d : steady.differences) {
      CHECK(d.relative == Approx(1.0));
      CHECK_FALSE(d.flagged);
    }
    slowerMachine.results[1].timing.fastest = 0.002 * 1.3;  // gather 2x beyond the machine's drift
    CHECK(compareReports(a, slowerMachine, 0.25).differences[1].flagged);
  }
  SECTION("the fastest repetitions are compared: a median pushed up by interference is not flagged") {
    BenchReport disturbed = a;
    disturbed.results[1].timing.seconds = 0.002;  // the same fastest call, 0.001
    CHECK(compareReports(a, disturbed, 0.25).differences[1].ratio == Approx(1.0));
    CHECK_FALSE(compareReports(a, disturbed, 0.25).differences[1].flagged);
  }
}

TEST_CASE("rounds combine into one timing whose spread covers how far the rounds differ") {
  auto round = [](double seconds, double spread) {
    Timing t;
    t.seconds = seconds;
    t.spread = spread;
    t.repetitions = 3;
    t.calls = 10;
    t.fastest = seconds * (1 - spread);
    return t;
  };
  const Timing one = combineRounds({round(0.002, 0.05)});
  CHECK(one.seconds == 0.002);
  CHECK(one.spread == 0.05);
  // Steady inside each round, drifting between them: the drift sets the spread.
  const Timing drift = combineRounds({round(1.0, 0.01), round(1.2, 0.02), round(0.9, 0.01)});
  CHECK(drift.seconds == 1.0);
  CHECK(drift.spread == Approx(0.15));
  CHECK(drift.repetitions == 9);
  CHECK(drift.fastest == Approx(0.9 * 0.99));
  // Noisy inside each round, level between them: the rounds' own spread stays.
  const Timing noisy = combineRounds({round(1.0, 0.3), round(1.01, 0.2), round(0.99, 0.4)});
  CHECK(noisy.spread == Approx(0.3));
}

TEST_CASE("tuv bench: a filtered run measures the case on each device beside its baseline and writes the report") {
  const fs::path dir = freshDir("bench_run");
  const fs::path json = dir / "gather.json";
  const CommandResult r =
      runTuv("bench --filter '^gather/256x256$' --repetitions 2 --rounds 2 --json " + json.string());
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  CHECK(r.output.find("limits (measured by tuv bench") != std::string::npos);
  const BenchReport report = parseReport(readFile(json), json.string());
  REQUIRE(report.devices.size() == testDeviceCount());
  REQUIRE(report.results.size() == 1 + testDeviceCount());  // the baseline, then each device
  CHECK(report.results[0].name == "remap_cv/256x256");
  CHECK(report.results[0].deviceIndex == -1);
  for (size_t i = 1; i < report.results.size(); ++i) {
    const Result& x = report.results[i];
    CHECK(x.name == "gather/256x256");
    CHECK(x.deviceIndex == int(i) - 1);
    CHECK(x.timing.repetitions == 2 * 2);  // two rounds of two
    CHECK(x.timing.seconds > 0);
    CHECK(x.work.bytes > 0);
    CHECK(x.peakFraction > 0);
    CHECK(x.baselineRatio == Approx(report.results[0].timing.seconds / x.timing.seconds));
  }
  // Compared with itself: every ratio 1, nothing flagged, exit 0.
  const CommandResult same = runTuv("bench --compare " + json.string() + " " + json.string());
  CHECK(same.exitCode == 0);
  CHECK(same.output.find("0 differ beyond the spread") != std::string::npos);
}

TEST_CASE(
    "tuv bench: rows that are parts of one measurement (a splat kernel, a UV pass, a relocation step), over two "
    "rounds") {
  const fs::path dir = freshDir("bench_parts");
  const fs::path json = dir / "parts.json";
  const CommandResult r = runTuv(
      "bench --devices 0 --filter '^(splat|uvopt_bin_texture|uvopt_adam|splat_resolve|relocate_match)/256x256$' "
      "--rounds 2 --json " +
      json.string());
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  const BenchReport report = parseReport(readFile(json), json.string());
  REQUIRE(report.results.size() == 6);  // splat_reference and splat, then the parts
  CHECK(report.results[1].name == "splat/256x256");
  for (size_t i = 2; i < report.results.size(); ++i) {
    const Result& x = report.results[i];
    INFO(x.name);
    CHECK(x.skipped.empty());
    CHECK(x.timing.seconds > 0);
    CHECK(x.timing.fastest <= x.timing.seconds);
    CHECK(x.timing.repetitions == 2 * 7);  // two rounds of the 7 timed calls behind a part
  }
  // A part gives its share of its step's time when the step ran too; the others have none.
  CHECK(report.results[2].name == "splat_resolve/256x256");
  CHECK(report.results[2].step == "splat/256x256");
  CHECK(report.results[2].stepShare == Approx(report.results[2].timing.seconds / report.results[1].timing.seconds));
  CHECK_THAT(r.output, Catch::Contains("% step"));
  for (size_t i = 3; i < report.results.size(); ++i) CHECK(report.results[i].stepShare == 0);
  CHECK(report.results[5].deviceIndex == -1);  // relocation runs on the host
}

TEST_CASE("tuv bench refuses bad flags and bad reports with one line, before measuring or writing anything") {
  const fs::path dir = freshDir("bench_bad");
  const fs::path json = dir / "out.json";
  writeFileAtomic(dir / "notes.json", "{\"schema\": \"something else\"}");
  const std::pair<std::string, std::string> cases[] = {
      {"--repetitions 0", "--repetitions: 0 is not in 1..1000"},
      {"--repetitions -3", "--repetitions: -3 is not in 1..1000"},
      {"--repetitions nan", "--repetitions"},
      {"--rounds 0", "--rounds: 0 is not in 1..100"},
      {"--rounds -2", "--rounds: -2 is not in 1..100"},
      {"--filter '('", "--filter: not a regular expression"},
      {"--filter nothing_like_this", "--filter: 'nothing_like_this' selects no case"},
      {"--json " + (dir / "missing" / "x.json").string(), "does not exist"},
      {"--compare " + (dir / "notes.json").string() + " " + (dir / "notes.json").string(),
       "notes.json: not a tuv bench report"},
      {"--compare " + (dir / "notes.json").string() + " " + (dir / "notes.json").string() + " --tolerance nan",
       "--tolerance: nan is not in (0, 10]"},
  };
  for (const auto& [flags, expected] : cases) {
    const CommandResult r =
        runTuv("bench " + flags + (flags.find("--json") == std::string::npos ? " --json " + json.string() : ""));
    INFO(flags << "\n" << r.output);
    CHECK(r.exitCode != 0);
    CHECK(r.output.find(expected) != std::string::npos);
    CHECK(r.output.find("limits (measured") == std::string::npos);
    CHECK_FALSE(fs::exists(json));
  }
}

TEST_CASE("tuning database: round trip, and a garbled, foreign or out-of-range entry is refused naming the file") {
  const TuningDatabase db{{"uvopt", {{"BIN", 8}, {"LOCAL", 128}}}, {"warp", {{"GATHER_LOCAL", 64}}}};
  CHECK(parseTuning(tuningJson(db, "key A"), "key A", "t.json") == db);
  auto message = [](const std::string& text) {
    try {
      parseTuning(text, "key A", "/cache/tuning-1.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  CHECK(message("{") == "/cache/tuning-1.json: not JSON (delete it, or make it again with tuv bench --tune)");
  CHECK(message(tuningJson(db, "key B")) == "/cache/tuning-1.json: not the tuning database of this device");
  CHECK(message("{\"key\": \"key A\", \"families\": {\"warp\": {\"GATHER_LOCAL\": 6.5}}}") ==
        "/cache/tuning-1.json: warp.GATHER_LOCAL: not an integer");

  // A value outside the family's candidates is refused when a kernel would run with it.
  const fs::path dir = freshDir("tuning_bad");
  const char* before = std::getenv("TUV_CACHE_DIR");
  const std::string saved = before ? before : "";
  setenv("TUV_CACHE_DIR", dir.c_str(), 1);
  const DeviceInfo& d = testDevice().info();
  writeTuning(d, {{"warp", {{"GATHER_LOCAL", 96}}}});
  try {
    tunedValues(d, warpTuning());
    FAIL("accepted a work-group size of 96");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()) == tuningFile(d) +
                                       ": warp.GATHER_LOCAL = 96 is not one of 32, 64, 128, 256, 512 (tuv bench "
                                       "--tune makes the file again)");
  }
  {
    const TuningOverride o("warp", {{"GATHER_LOCAL", 32}, {"SPLAT_LOCAL", 64}});
    CHECK(tunedValues(d, warpTuning()).at("GATHER_LOCAL") == 32);
  }
  writeTuning(d, {});
  CHECK(tunedValues(d, warpTuning()).at("GATHER_LOCAL") == 256);  // the default
  before ? setenv("TUV_CACHE_DIR", saved.c_str(), 1) : unsetenv("TUV_CACHE_DIR");
}

TEST_CASE("tuned sizes are what the kernels run with, and gather, splat and the UV step still match their references") {
  Device& device = testDevice();
  const TuningOverride warp("warp", {{"GATHER_LOCAL", 32}, {"SPLAT_LOCAL", 64}});
  const TuningOverride uvopt("uvopt", {{"LOCAL", 128}, {"BIN", 8}, {"BIN_RUN", 4}, {"BIN_LOCAL", 2}});
  std::mt19937 rng(7);
  WarpKernels kernels(device);
  for (const WarpRoutine& r : {WarpRoutine{WarpDirection::Gather, Sampling::Bilinear, {}},
                               WarpRoutine{WarpDirection::Splat, Sampling::Bilinear, {}}}) {
    const WarpInputs in = r.randomInputs({{45, 37}, AtlasLayout::densePose(12), 24, 0.9, 0, 5}, rng);
    CHECK(maxAbsDiff(r.run(kernels, in), r.reference(in)) <= r.tolerance());
  }
  UvOptimizer opt(device);
  const UvOptInputs in = UvOptRoutine::randomInputs(11, 40, 30, 12);
  const ObjectiveWeights w;
  cv::Mat g, gRef;
  const ObjectiveValue v = UvOptRoutine::run(opt, in, w, &g), ref = UvOptRoutine::reference(in, w, &gRef);
  CHECK(v.image == Approx(ref.image).epsilon(UvOptRoutine::kTermEpsilon).margin(UvOptRoutine::kTermMargin));
  CHECK(cv::norm(g - gRef) <= UvOptRoutine::kGradientError * cv::norm(gRef));
}
