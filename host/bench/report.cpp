#include "host/bench/report.hpp"

#include <algorithm>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <map>

#include <nlohmann/json.hpp>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"

namespace tuv::bench {

namespace {
using nlohmann::json;

std::string deviceLabel(int index) { return index < 0 ? "host" : "#" + std::to_string(index); }

void printLimits(const char* label, const std::string& what, const Limits& l) {
  std::printf("  %-5s %-50.50s copy %6.1f GB/s, triad %6.1f GB/s, FMA %6.1f GFLOP/s", label, what.c_str(), l.copyGBs,
              l.triadGBs, l.fmaGFlops);
  if (l.scalarFmaGFlops > 0) std::printf(" (scalar work-items %.1f)", l.scalarFmaGFlops);
  std::printf("\n");
}

// "12.3" with as many digits as make sense for the value.
std::string number(double v) {
  char buf[32];
  if (v <= 0) return "-";
  std::snprintf(buf, sizeof buf, v >= 100 ? "%.0f" : v >= 10 ? "%.1f" : v >= 1 ? "%.2f" : "%.3f", v);
  return buf;
}
}  // namespace

TablePrinter::TablePrinter(const BenchReport& report, size_t cases, int rounds)
    : cases_(cases), steps_(cases * static_cast<size_t>(std::max(rounds, 1))), started_(Clock::now()) {
  std::printf("limits (measured by tuv bench; cached per device, --remeasure-limits measures again):\n");
  printLimits("host", report.hostCpu + ", " + std::to_string(report.hostThreads) + " threads", report.hostLimits);
  for (size_t i = 0; i < report.devices.size(); ++i) {
    const DeviceInfo& d = report.devices[i].info;
    printLimits(deviceLabel(static_cast<int>(i)).c_str(), d.name + " (" + d.platform + ")", report.devices[i].limits);
  }
  std::printf("\n%-18s %-28s %-6s %9s %6s %9s %8s %8s %10s %s\n", "kernel", "size", "device", "ms/call", "+-%", "Mpx/s",
              "GB/s", "GFLOP/s", "of peak", "vs baseline (>1: faster)");
  std::fflush(stdout);
}

void TablePrinter::starting(const Result& r) {
  if (!::isatty(2)) return;
  const double elapsed = secondsSince(started_);
  std::string eta = done_ ? ", ETA " + formatDuration(elapsed / done_ * (steps_ - std::min(done_, steps_))) : "";
  std::fprintf(stderr, "\r\033[K[%zu/%zu] %s on %s%s", done_ + 1, steps_, r.name.c_str(),
               deviceLabel(r.deviceIndex).c_str(), eta.c_str());
  std::fflush(stderr);
}

void TablePrinter::measured() { ++done_; }

void TablePrinter::skipRounds(int rounds) { done_ += static_cast<size_t>(std::max(rounds, 0)); }

void TablePrinter::row(const Result& r) {
  ++done_;
  if (::isatty(2)) std::fprintf(stderr, "\r\033[K");
  const std::string device = deviceLabel(r.deviceIndex);
  if (!r.skipped.empty()) {
    std::printf("%-18s %-28s %-6s   skipped: %s\n", r.family.c_str(), r.size.c_str(), device.c_str(),
                r.skipped.c_str());
  } else {
    const double s = r.timing.seconds;
    char peak[32] = "-";
    if (r.peakFraction > 0)
      std::snprintf(peak, sizeof peak, "%.1f%% %s", 100 * r.peakFraction, r.bound == "fma" ? "fma" : "bw");
    else if (r.stepShare > 0)
      std::snprintf(peak, sizeof peak, "%.1f%% step", 100 * r.stepShare);
    std::string versus;
    if (r.baselineRatio > 0) versus = number(r.baselineRatio) + "x " + r.baseline.substr(0, r.baseline.find('/'));
    std::printf("%-18s %-28s %-6s %9.3f %6.1f %9s %8s %8s %10s %s\n", r.family.c_str(), r.size.c_str(), device.c_str(),
                1e3 * s, 100 * r.timing.spread, number(r.work.pixels / s * 1e-6).c_str(),
                number(r.work.bytes / s * 1e-9).c_str(), number(r.work.flops / s * 1e-9).c_str(), peak, versus.c_str());
  }
  std::fflush(stdout);
}

void TablePrinter::finish() {
  std::printf(
      "\nms/call: median of the repetitions (of the rounds' medians with --rounds); +-%%: half their range (with "
      "--rounds, the larger of the rounds' own, their median, and half the range of their medians). of peak: the "
      "larger of GB/s over "
      "the bandwidth "
      "and GFLOP/s over the FMA rate of the limits above (bw / fma); for a part of a step timed alone, its share of "
      "the "
      "step's time (step). Baselines run on the host.\n"
      "%zu cases in %s.\n",
      cases_, formatDuration(secondsSince(started_)).c_str());
}

// ---------------------------------------------------------------- JSON
namespace {
// The member `key` of `j`, of the JSON type `T` reads, or InputError naming the file and key.
template <class T>
T member(const json& j, const char* key, const std::string& file) {
  if (!j.is_object() || !j.contains(key)) throw InputError(file, std::string("missing \"") + key + "\"");
  const json& v = j[key];
  const bool ok = std::is_same_v<T, std::string> ? v.is_string()
                  : std::is_same_v<T, bool>      ? v.is_boolean()
                                                 : v.is_number();
  if (!ok) throw InputError(file, std::string("\"") + key + "\" has the wrong type");
  T value = v.get<T>();
  if constexpr (std::is_floating_point_v<T>)
    if (!std::isfinite(value) || value < 0) throw InputError(file, std::string("\"") + key + "\" is not a number >= 0");
  return value;
}
}  // namespace

std::string reportJson(const BenchReport& report) {
  json devices = json::array(), results = json::array();
  for (size_t i = 0; i < report.devices.size(); ++i) {
    const DeviceInfo& d = report.devices[i].info;
    devices.push_back({{"position", i},
                       {"index", d.index},
                       {"name", d.name},
                       {"platform", d.platform},
                       {"driver", d.driver},
                       {"version", d.version},
                       {"compute_units", d.computeUnits},
                       {"limits", limitsToJson(report.devices[i].limits)}});
  }
  for (const Result& r : report.results) {
    const double s = r.timing.seconds;
    auto per = [s](double amount) { return s > 0 ? amount / s : 0.0; };
    results.push_back({{"name", r.name},
                       {"family", r.family},
                       {"size", r.size},
                       {"device", r.device},
                       {"device_position", r.deviceIndex},
                       {"seconds", s},
                       {"spread", r.timing.spread},
                       {"fastest_seconds", r.timing.fastest},
                       {"repetitions", r.timing.repetitions},
                       {"calls_per_repetition", r.timing.calls},
                       {"pixels", r.work.pixels},
                       {"bytes", r.work.bytes},
                       {"flops", r.work.flops},
                       {"mpx_per_s", per(r.work.pixels) * 1e-6},
                       {"gb_per_s", per(r.work.bytes) * 1e-9},
                       {"gflop_per_s", per(r.work.flops) * 1e-9},
                       {"bound", r.bound},
                       {"peak_fraction", r.peakFraction},
                       {"baseline", r.baseline},
                       {"baseline_ratio", r.baselineRatio},
                       {"step", r.step},
                       {"step_share", r.stepShare},
                       {"skipped", r.skipped}});
  }
  const json j = {
      {"schema", "tuv-bench/1"},
      {"created", report.created},
      {"quick", report.quick},
      {"host", {{"cpu", report.hostCpu}, {"threads", report.hostThreads}, {"limits", limitsToJson(report.hostLimits)}}},
      {"devices", devices},
      {"results", results}};
  return j.dump(1) + "\n";
}

BenchReport parseReport(const std::string& text, const std::string& file) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception&) {
    throw InputError(file, "not JSON (a tuv bench --json report was expected)");
  }
  if (!j.is_object() || !j.contains("schema") || j["schema"] != "tuv-bench/1")
    throw InputError(file, "not a tuv bench report (schema tuv-bench/1)");
  BenchReport r;
  r.created = member<std::string>(j, "created", file);
  r.quick = member<bool>(j, "quick", file);
  const json& host = j["host"];
  r.hostCpu = member<std::string>(host, "cpu", file);
  r.hostThreads = member<unsigned>(host, "threads", file);
  if (!host.contains("limits")) throw InputError(file, "missing host \"limits\"");
  r.hostLimits = limitsFromJson(host["limits"], file);
  if (!j.contains("devices") || !j["devices"].is_array() || !j.contains("results") || !j["results"].is_array())
    throw InputError(file, "\"devices\" and \"results\" must be arrays");
  for (const json& d : j["devices"]) {
    DeviceLimits dl;
    dl.info.name = member<std::string>(d, "name", file);
    dl.info.platform = member<std::string>(d, "platform", file);
    dl.info.driver = member<std::string>(d, "driver", file);
    if (!d.contains("limits")) throw InputError(file, "a device has no \"limits\"");
    dl.limits = limitsFromJson(d["limits"], file);
    r.devices.push_back(dl);
  }
  for (const json& e : j["results"]) {
    Result x;
    x.name = member<std::string>(e, "name", file);
    x.family = member<std::string>(e, "family", file);
    x.size = member<std::string>(e, "size", file);
    x.device = member<std::string>(e, "device", file);
    x.deviceIndex = member<int>(e, "device_position", file);
    if (x.deviceIndex < -1 || x.deviceIndex >= static_cast<int>(r.devices.size()))
      throw InputError(file, x.name + ": \"device_position\" names no device of the report");
    x.timing = {member<double>(e, "seconds", file), member<double>(e, "spread", file),
                member<int>(e, "repetitions", file), member<int>(e, "calls_per_repetition", file),
                member<double>(e, "fastest_seconds", file)};
    x.work = {member<double>(e, "pixels", file), member<double>(e, "bytes", file), member<double>(e, "flops", file)};
    x.bound = member<std::string>(e, "bound", file);
    x.peakFraction = member<double>(e, "peak_fraction", file);
    x.baseline = member<std::string>(e, "baseline", file);
    x.baselineRatio = member<double>(e, "baseline_ratio", file);
    x.skipped = member<std::string>(e, "skipped", file);
    if (e.contains("step")) {  // files from before parts had shares have neither
      x.step = member<std::string>(e, "step", file);
      x.stepShare = member<double>(e, "step_share", file);
    }
    r.results.push_back(x);
  }
  return r;
}

// ---------------------------------------------------------------- --compare
namespace {
// The fastest repetitions: on a shared machine interference only ever adds time, so the least
// disturbed call is the steadier figure between runs (medians drift more).
double best(const Timing& t) { return t.fastest > 0 ? t.fastest : t.seconds; }
}  // namespace

Comparison compareReports(const BenchReport& a, const BenchReport& b, double floor) {
  std::map<std::pair<std::string, int>, const Result*> inA;
  for (const Result& r : a.results)
    if (r.skipped.empty() && r.timing.seconds > 0) inA[{r.name, r.deviceIndex}] = &r;
  Comparison out;
  std::vector<double> hostBaselines;
  for (const Result& rb : b.results) {
    const auto it = inA.find({rb.name, rb.deviceIndex});
    if (it == inA.end() || !rb.skipped.empty() || rb.timing.seconds <= 0) continue;
    const Result& ra = *it->second;
    Difference d{rb.name, deviceLabel(rb.deviceIndex), best(ra.timing), best(rb.timing), 0, 0, 0, false};
    d.ratio = d.secondsB / d.secondsA;
    d.tolerance = std::max(floor, 2 * (ra.timing.spread + rb.timing.spread));
    if (rb.deviceIndex < 0 && rb.baseline.empty()) hostBaselines.push_back(d.ratio);
    out.differences.push_back(d);
  }
  // The machine's own drift between the runs, as the host's baselines saw it: every kernel is
  // judged against it (the two runs of one build here: every case 0.8x as long in the second).
  out.machine = hostBaselines.empty() ? 1 : median(hostBaselines);
  out.baselines = hostBaselines.size();
  for (Difference& d : out.differences) {
    d.relative = d.ratio / out.machine;
    d.flagged = d.relative > 1 + d.tolerance || d.relative < 1 / (1 + d.tolerance);
  }
  return out;
}

int printComparison(const Comparison& c, const std::string& nameA, const std::string& nameB) {
  std::printf("A = %s\nB = %s\n", nameA.c_str(), nameB.c_str());
  if (c.baselines)
    std::printf(
        "the machine: its %zu host baselines took %.3fx as long in B (their median); each B/A is judged "
        "divided by it\n",
        c.baselines, c.machine);
  std::printf("\n%-46s %-6s %10s %10s %7s %9s %9s\n", "kernel", "device", "A best ms", "B best ms", "B/A", "/machine",
              "allowed");
  int flagged = 0;
  for (const Difference& d : c.differences) {
    flagged += d.flagged;
    std::printf("%-46s %-6s %10.3f %10.3f %7.3f %9.3f %8.0f%%  %s\n", d.name.c_str(), d.device.c_str(),
                1e3 * d.secondsA, 1e3 * d.secondsB, d.ratio, d.relative, 100 * d.tolerance,
                !d.flagged       ? ""
                : d.relative > 1 ? "SLOWER in B"
                                 : "FASTER in B");
  }
  std::printf("\n%zu kernels in both runs; %d differ beyond the spread\n", c.differences.size(), flagged);
  return flagged;
}

}  // namespace tuv::bench
