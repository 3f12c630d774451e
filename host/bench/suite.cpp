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
  std::sort(perCall.begin(), perCall.end());
  const size_t n = perCall.size();
  t.seconds = n % 2 ? perCall[n / 2] : 0.5 * (perCall[n / 2 - 1] + perCall[n / 2]);
  t.spread = (perCall.back() - perCall.front()) / 2 / t.seconds;
  t.fastest = perCall.front();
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
    r.timing = p.call ? timeCalls(p.call, repetitions, minSeconds) : Timing{p.seconds, p.spread, 1, 1, p.seconds};
  } catch (const cl::Error& e) {
    r.skipped = std::string("OpenCL error in ") + e.what() + " (" + clErrorName(e.err()) + ")";
  } catch (const Error& e) {
    r.skipped = e.what();
  }
}
}  // namespace

BenchReport runSuite(const SuiteOptions& options, const std::vector<BenchCase>& cases) {
  if (options.repetitions < 1 || options.repetitions > 1000)
    throw UsageError("--repetitions: " + std::to_string(options.repetitions) + " is not in 1..1000");
  const std::vector<const BenchCase*> todo = selected(cases, options.filter);
  const auto devices = openDevices(effectiveDeviceSpec(options.devices));
  BenchReport report;
  report.created = isoNow();
  report.quick = options.quick;
  report.hostCpu = hostCpuModel();
  report.hostThreads = std::max(1u, std::thread::hardware_concurrency());
  report.hostLimits = hostLimits(options.remeasure);
  for (auto& d : devices) report.devices.push_back({d->info(), deviceLimits(*d, options.remeasure)});
  size_t count = 0;
  for (const BenchCase* c : todo) count += c->onDevice ? devices.size() : 1;
  TablePrinter table(report, count);
  const int repetitions = options.quick ? std::min(options.repetitions, 3) : options.repetitions;
  const double minSeconds = options.quick ? 0.05 : 0.2;
  std::map<std::string, double> baselineSeconds;  // by name
  auto measure = [&](const BenchCase& c, Device& device, int index) {
    Result r{c.name(),   c.family, c.size, index < 0 ? "host" : device.info().name, index, {}, {}, "", 0,
             c.baseline, 0,        ""};
    table.starting(r);
    measureCase(c, device, repetitions, minSeconds, r);
    rateAgainst(index < 0 ? report.hostLimits : report.devices[index].limits, r);
    if (!c.onDevice && r.timing.seconds > 0) baselineSeconds[r.name] = r.timing.seconds;
    const auto base = baselineSeconds.find(c.baseline);
    if (base != baselineSeconds.end() && r.timing.seconds > 0) r.baselineRatio = base->second / r.timing.seconds;
    table.row(r);
    report.results.push_back(r);
  };
  for (const BenchCase* c : todo) {
    if (!c->onDevice) {
      measure(*c, *devices.front(), -1);
      continue;
    }
    for (size_t i = 0; i < devices.size(); ++i) measure(*c, *devices[i], static_cast<int>(i));
  }
  table.finish();
  return report;
}

}  // namespace tuv::bench
