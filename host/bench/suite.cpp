#include "host/bench/suite.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <map>
#include <regex>
#include <set>
#include <thread>

#include "host/bench/report.hpp"
#include "host/core/errors.hpp"
#include "host/core/timing.hpp"

namespace tuv::bench {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

Timing timeCalls(const std::function<void()>& call, int repetitions, double minSeconds) {
  auto t0 = Clock::now();
  call();  // builds programs, compiles PoCL's work-group functions, allocates
  const double first = std::max(secondsSince(t0), 1e-6);
  Timing t;
  t.repetitions = std::max(1, repetitions);
  t.calls = std::max(1, static_cast<int>(std::ceil(minSeconds / first)));
  std::vector<double> perCall;
  for (int r = 0; r < t.repetitions; ++r) {
    t0 = Clock::now();
    for (int c = 0; c < t.calls; ++c) call();
    perCall.push_back(secondsSince(t0) / t.calls);
  }
  return timingOf(perCall, t.calls);
}

Timing timingOf(std::vector<double> perCall, int calls) {
  Timing t;
  if (perCall.empty()) return t;
  t.repetitions = static_cast<int>(perCall.size());
  t.calls = calls;
  t.seconds = median(perCall);
  const auto [lo, hi] = std::minmax_element(perCall.begin(), perCall.end());
  t.spread = t.seconds > 0 ? (*hi - *lo) / 2 / t.seconds : 0;
  t.fastest = *lo;
  return t;
}

Timing combineRounds(const std::vector<Timing>& rounds) {
  if (rounds.empty()) return {};
  if (rounds.size() == 1) return rounds.front();
  std::vector<double> medians, spreads;
  Timing t = rounds.front();
  t.repetitions = 0;
  for (const Timing& r : rounds) {
    medians.push_back(r.seconds);
    spreads.push_back(r.spread);
    t.repetitions += r.repetitions;
    t.fastest = std::min(t.fastest, r.fastest);
  }
  t.seconds = median(medians);
  const auto [lo, hi] = std::minmax_element(medians.begin(), medians.end());
  t.spread = t.seconds > 0 ? std::max(median(spreads), (*hi - *lo) / 2 / t.seconds) : 0;
  return t;
}

namespace {
std::string isoNow() {
  const std::time_t now = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return buf;
}

// The limit a case comes closest to, and how close: bytes against the bandwidth, flops
// against the FMA rate.
void rateAgainst(const Limits& limits, Result& r) {
  if (r.timing.seconds <= 0) return;
  const double bw = r.work.bytes / r.timing.seconds * 1e-9 / limits.bandwidthGBs();
  const double fma = r.work.flops / r.timing.seconds * 1e-9 / limits.fmaGFlops;
  if (r.work.bytes <= 0 && r.work.flops <= 0) return;
  r.bound = bw >= fma ? "bandwidth" : "fma";
  r.peakFraction = std::max(bw, fma);
}

// The selected cases, each baseline before the first case that is compared with it.
std::vector<const BenchCase*> selected(const std::vector<BenchCase>& cases, const std::string& filter) {
  std::regex pattern;
  try {
    pattern = std::regex(filter.empty() ? "." : filter);
  } catch (const std::regex_error& e) {
    throw UsageError("--filter: not a regular expression: " + filter);
  }
  std::set<std::string> wanted;
  for (const BenchCase& c : cases)
    if (std::regex_search(c.name(), pattern)) {
      wanted.insert(c.name());
      if (!c.baseline.empty()) wanted.insert(c.baseline);
    }
  std::vector<const BenchCase*> out;
  for (const BenchCase& c : cases)
    if (wanted.count(c.name())) out.push_back(&c);
  if (out.empty()) throw UsageError("--filter: '" + filter + "' selects no case (tuv bench --list names them)");
  return out;
}
// Prepares and times one case into r; a case that cannot run says why in r.skipped.
void measureCase(const BenchCase& c, Device& device, int repetitions, double minSeconds, Result& r) {
  try {
    const Prepared p = c.prepare(&device);
    r.work = p.work;
    r.skipped = p.skipped;
    if (!p.skipped.empty()) return;
    r.timing = p.call ? timeCalls(p.call, repetitions, minSeconds)
                      : Timing{p.seconds, p.spread, p.repetitions, 1, p.fastest > 0 ? p.fastest : p.seconds};
  } catch (const cl::Error& e) {
    r.skipped = std::string("OpenCL error in ") + e.what() + " (" + clErrorName(e.err()) + ")";
  } catch (const Error& e) {
    r.skipped = e.what();
  }
}

// Every (case, device) a round times, in order; device index -1 = on the host.
std::vector<std::pair<const BenchCase*, int>> caseRuns(const std::vector<const BenchCase*>& todo, size_t devices) {
  std::vector<std::pair<const BenchCase*, int>> runs;
  for (const BenchCase* c : todo) {
    if (!c->onDevice) runs.emplace_back(c, -1);
    for (size_t i = 0; c->onDevice && i < devices; ++i) runs.emplace_back(c, static_cast<int>(i));
  }
  return runs;
}

void checkOptions(const SuiteOptions& options) {
  if (options.repetitions < 1 || options.repetitions > 1000)
    throw UsageError("--repetitions: " + std::to_string(options.repetitions) + " is not in 1..1000");
  if (options.rounds < 1 || options.rounds > 100)
    throw UsageError("--rounds: " + std::to_string(options.rounds) + " is not in 1..100");
}

BenchReport startReport(const SuiteOptions& options, const std::vector<std::shared_ptr<Device>>& devices) {
  BenchReport report;
  report.created = isoNow();
  report.quick = options.quick;
  report.hostCpu = hostCpuModel();
  report.hostThreads = std::max(1u, std::thread::hardware_concurrency());
  report.hostLimits = hostLimits(options.remeasure);
  for (auto& d : devices) report.devices.push_back({d->info(), deviceLimits(*d, options.remeasure)});
  return report;
}
}  // namespace

namespace {
// Every row's time so far, by case name and device position (-1: the host).
using RowSeconds = std::map<std::pair<std::string, int>, double>;

// Records r's time; its ratio to its baseline (a host case, timed before it) and, for a part of a
// step, its share of the step's time on the same device.
void relate(const BenchCase& c, Result& r, RowSeconds& seconds) {
  if (!r.skipped.empty() || r.timing.seconds <= 0) return;
  seconds[{r.name, r.deviceIndex}] = r.timing.seconds;
  const auto base = seconds.find({c.baseline, -1});
  if (base != seconds.end()) r.baselineRatio = base->second / r.timing.seconds;
  const auto step = seconds.find({c.step, r.deviceIndex});
  if (!c.step.empty() && step != seconds.end()) {
    r.step = c.step;
    r.stepShare = r.timing.seconds / step->second;
  }
}
}  // namespace

BenchReport runSuite(const SuiteOptions& options, const std::vector<BenchCase>& cases) {
  checkOptions(options);
  const std::vector<const BenchCase*> todo = selected(cases, options.filter);
  const auto devices = openDevices(effectiveDeviceSpec(options.devices));
  BenchReport report = startReport(options, devices);
  const auto runs = caseRuns(todo, devices.size());
  TablePrinter table(report, runs.size(), options.rounds);
  const int repetitions = options.quick ? std::min(options.repetitions, 3) : options.repetitions;
  const double minSeconds = options.quick ? 0.05 : 0.2;
  std::vector<std::vector<Timing>> timings(runs.size());
  RowSeconds seconds;
  // A case's row once its last round is timed (a skipped case's at once).
  auto finish = [&](const BenchCase& c, Result& r, size_t k) {
    r.timing = combineRounds(timings[k]);
    rateAgainst(r.deviceIndex < 0 ? report.hostLimits : report.devices[r.deviceIndex].limits, r);
    relate(c, r, seconds);
    table.row(r);
    report.results.push_back(r);
  };
  std::vector<bool> reported(runs.size(), false);
  for (int round = 0; round < options.rounds; ++round)
    for (size_t k = 0; k < runs.size(); ++k) {
      if (reported[k]) continue;
      const auto [c, index] = runs[k];
      Device& device = index < 0 ? *devices.front() : *devices[index];
      Result r{c->name(),   c->family, c->size, index < 0 ? "host" : device.info().name, index, {}, {}, "", 0,
               c->baseline, 0,         ""};
      table.starting(r);
      measureCase(*c, device, repetitions, minSeconds, r);
      if (r.skipped.empty()) timings[k].push_back(r.timing);
      reported[k] = round + 1 == options.rounds || !r.skipped.empty();
      if (!reported[k]) {
        table.measured();
        continue;
      }
      table.skipRounds(options.rounds - 1 - round);  // a case skipped early has no rounds left
      finish(*c, r, k);
    }
  table.finish();
  return report;
}

}  // namespace tuv::bench
