// tuv bench: every kernel family timed on each device against the device's own limits and a
// baseline from the same run (host/bench); --compare sets two runs side by side.
#include <cmath>
#include <cstdio>

#include "cli/commands.hpp"
#include "host/bench/cases.hpp"
#include "host/bench/report.hpp"
#include "host/bench/tune.hpp"
#include "host/core/errors.hpp"
#include "host/core/files.hpp"

namespace tuv::cli {

namespace {
struct BenchFlags {
  bench::SuiteOptions suite;
  std::string json;
  std::vector<std::string> compare;
  double tolerance = 0.25;
  bool list = false;
  bool tune = false;
};

int listCases(const std::vector<bench::BenchCase>& cases) {
  for (const bench::BenchCase& c : cases)
    std::printf("%-46s %-6s %s%s\n", c.name().c_str(), c.onDevice ? "device" : "host", c.what.c_str(),
                c.baseline.empty() ? "" : (" (against " + c.baseline + ")").c_str());
  return 0;
}

int compare(const BenchFlags& f) {
  if (!std::isfinite(f.tolerance) || f.tolerance <= 0 || f.tolerance > 10)
    throw UsageError("--tolerance: " + std::to_string(f.tolerance) + " is not in (0, 10]");
  const bench::BenchReport a = bench::parseReport(readFile(f.compare[0]), f.compare[0]);
  const bench::BenchReport b = bench::parseReport(readFile(f.compare[1]), f.compare[1]);
  const bench::Comparison comparison = bench::compareReports(a, b, f.tolerance);
  if (comparison.differences.empty()) throw InputError(f.compare[1], "no kernel measured in both runs");
  return bench::printComparison(comparison, f.compare[0] + " (" + a.created + ")",
                                f.compare[1] + " (" + b.created + ")") > 0
             ? 3
             : 0;
}

int run(BenchFlags& f) {
  const auto cases = bench::benchCases(f.suite.quick);
  if (f.list) return listCases(cases);
  if (!f.compare.empty()) return compare(f);
  if (f.tune) {
    bench::tuneDevices(f.suite, cases);
    return 0;
  }
  if (!f.json.empty()) {  // refused now, not after minutes of measuring
    const fs::path folder = fs::absolute(f.json).parent_path();
    if (!fs::is_directory(folder)) throw UsageError("--json: folder " + folder.string() + " does not exist");
  }
  const bench::BenchReport report = bench::runSuite(f.suite, cases);
  if (!f.json.empty()) {
    writeFileAtomic(f.json, bench::reportJson(report));
    std::printf("wrote %s\n", f.json.c_str());
  }
  return 0;
}
}  // namespace

Command addBenchCommand(CLI::App& root) {
  auto* app =
      addCommand(root, "bench", "kernel benchmarks: every family on each device, against its limits and a baseline",
                 "Every kernel family (gather, splat, the UV-optimization step, extension, relocation, the\n"
                 "network layers) at 256x256, 720x940 and 1920x1080, on each device --devices selects. Each row:\n"
                 "the median time per call, the half-range of the repetitions, Mpx/s, GB/s, GFLOP/s, the\n"
                 "fraction of the limit it comes closest to, and the ratio to its baseline (cv::remap, the C++\n"
                 "reference, PyTorch, one thread) measured in the same run. The limits are measured by the suite\n"
                 "(a streaming copy and triad, an FMA chain; the host's in plain C++ on every core) and cached\n"
                 "per device beside the compiled kernels ($TUV_CACHE_DIR).\n\n"
                 "  tuv bench --quick                      # the whole suite in about a minute on 2 cores\n"
                 "  tuv bench --filter 'gather|splat' --json warp.json\n"
                 "  tuv bench --rounds 3 --json after.json  # spreads that include the drift between rounds\n"
                 "  tuv bench --compare before.json after.json   # exit 3 when a kernel differs beyond the spread\n"
                 "  tuv bench --tune                       # writes <cache>/tuning-<device key>.json\n");
  auto f = std::make_shared<BenchFlags>();
  addDeviceFlags(*app, f->suite.devices);
  app->add_option("--filter", f->suite.filter, "only the cases whose name matches this regular expression");
  app->add_option("--json", f->json, "also write the results as JSON (schema tuv-bench/1) to this file");
  app->add_option("--repetitions", f->suite.repetitions, "repetitions of each case (the median is reported)")
      ->capture_default_str();
  app->add_option("--rounds", f->suite.rounds,
                  "time the whole selection this many times, one after the other: each case's spread then "
                  "includes the machine's drift over the run (for --compare)")
      ->capture_default_str();
  app->add_flag("--quick", f->suite.quick, "3 short repetitions, and no paper-preset generator step");
  app->add_flag("--remeasure-limits", f->suite.remeasure, "measure the limits again instead of reading the cache");
  app->add_flag("--list", f->list, "list the cases and their baselines, run nothing");
  app->add_flag("--tune", f->tune,
                "search each device's work-group sizes, pixels per work-item and bin sizes, and store the best in "
                "its tuning database (the kernels read it; an untuned device runs with the defaults)");
  app->add_option("--compare", f->compare,
                  "A.json B.json: B's fastest time over A's for each kernel in both, judged against the machine's "
                  "drift (the median ratio of the host's baselines)")
      ->expected(2)
      ->check(CLI::ExistingFile);
  app->add_option("--tolerance", f->tolerance,
                  "--compare's least allowed difference B/A - 1 (default 0.25; twice the runs' spreads when larger)");
  return {app, [f] { return run(*f); }};
}

}  // namespace tuv::cli
