#pragma once
// `tuv bench`: every kernel family timed on each device at three frame sizes, against the
// device's own limits (host/bench/limits.hpp) and a baseline measured in the same run. The
// catalogue of cases is host/bench/cases.cpp; the table, the JSON and --compare are
// host/bench/report.hpp.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "host/bench/limits.hpp"
#include "host/runtime/opencl.hpp"

namespace tuv::bench {

// What one call of a case does: pixels (or texels) handled, bytes read + written, flops.
struct Work {
  double pixels = 0, bytes = 0, flops = 0;
};

// A case made ready to time: its inputs made, `call` does one call and waits for its device.
// A baseline that times itself (PyTorch) gives `seconds` instead of a call; a case that cannot
// run here says why in `skipped`.
struct Prepared {
  Prepared() = default;
  Prepared(std::function<void()> timed, Work done) : call(std::move(timed)), work(done) {}
  std::function<void()> call;
  Work work;
  double seconds = 0, spread = 0, fastest = 0;  // a self-timed case's (fastest 0: its seconds)
  int repetitions = 1;                          // ... and the calls they come from
  std::string skipped;
};

struct BenchCase {
  std::string family;    // "gather": what --filter and the tuning database name
  std::string size;      // "720x940", or a layer shape ("cpu_b24")
  std::string baseline;  // the name of the case this one is compared with ("" = none)
  bool onDevice = true;  // run on each selected device; else once, on the host
  std::string what;      // one line for the table's legend
  std::function<Prepared(Device*)> prepare;
  // For one part of a step timed alone (the UV step's passes, the splat's kernels, relocation's
  // steps): the step's case, whose time the part's row gives its share of ("" = not a part).
  std::string step = "";
  std::string name() const { return family + "/" + size; }
};

struct Timing {
  double seconds = 0;              // the median over the repetitions of the time per call
  double spread = 0;               // (slowest - fastest) / 2 / median over the repetitions
  int repetitions = 0, calls = 0;  // calls per repetition
  double fastest = 0;              // the fastest repetition's time per call
};

double median(std::vector<double> v);  // 0 for none
// The timing of repetitions that took `perCall` seconds a call each (at least one).
Timing timingOf(std::vector<double> perCall, int calls = 1);
// Times `call`: one untimed call, then `repetitions` repetitions of as many calls as fill
// `minSeconds` (at least one).
Timing timeCalls(const std::function<void()>& call, int repetitions, double minSeconds);
// One timing from a case's rounds: the median of their medians; the spread the larger of the
// rounds' own (their median) and the half-range of their medians over that median.
Timing combineRounds(const std::vector<Timing>& rounds);

struct Result {
  std::string name, family, size, device;  // device: the device's name, or "host"
  int deviceIndex = -1;                    // in BenchReport::devices; -1 = host
  Timing timing;
  Work work;
  std::string bound;        // "bandwidth" or "fma": the limit this case comes closest to
  double peakFraction = 0;  // of that limit (0: no work counted)
  std::string baseline;     // the baseline's name, and its time / this time (> 1: faster)
  double baselineRatio = 0;
  std::string skipped;  // why it did not run
  std::string step;     // a part's step (BenchCase::step), and this time / the step's
  double stepShare = 0;
};

struct DeviceLimits {
  DeviceInfo info;
  Limits limits;
};

struct BenchReport {
  std::string created;  // ISO 8601, UTC
  bool quick = false;
  std::string hostCpu;
  unsigned hostThreads = 0;
  Limits hostLimits;
  std::vector<DeviceLimits> devices;
  std::vector<Result> results;
};

struct SuiteOptions {
  std::string devices;     // --devices (empty: $TUV_DEVICES, else all)
  std::string filter;      // --filter: an ECMAScript regex searched in each case's name
  int repetitions = 5;     // --repetitions
  int rounds = 1;          // --rounds: the whole selection timed this many times, one after the other
  bool quick = false;      // --quick: 3 repetitions of >= 0.05 s, else of >= 0.2 s
  bool remeasure = false;  // --remeasure-limits
};

// Runs the cases the filter selects (and their baselines), printing each row as it is
// measured; the baselines run on the host, once a round. With several rounds, each case's time is the
// median of its rounds' and its spread takes in how far the rounds differ: the drift of the
// machine over the run, which back-to-back repetitions do not see (what --compare needs).
BenchReport runSuite(const SuiteOptions& options, const std::vector<BenchCase>& cases);

}  // namespace tuv::bench
