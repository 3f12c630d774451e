#include "host/bench/tune.hpp"

#include <algorithm>
#include <cstdio>

#include "host/core/errors.hpp"
#include "host/optimize/optimizer.hpp"
#include "host/runtime/tuning.hpp"
#include "host/warp/warp.hpp"

namespace tuv::bench {

namespace {
// Which case each parameter is timed on.
struct TuneTarget {
  const TunableFamily& family;
  std::vector<std::string> parameters;
  std::string caseName;
};

constexpr int kRepetitions = 3;
constexpr double kMinSeconds = 0.1;
// A candidate replaces the value so far only when this much faster: smaller differences are
// within this VM's run-to-run noise, and the defaults were chosen by hand on it.
constexpr double kMargin = 0.95;

const BenchCase& caseNamed(const std::vector<BenchCase>& cases, const std::string& name) {
  for (const BenchCase& c : cases)
    if (c.name() == name) return c;
  throw Error("tuv bench --tune: no case " + name);
}

TunedValues defaultsOf(const TunableFamily& family) {
  TunedValues v;
  for (const TuningParameter& p : family.parameters) v[p.name] = p.defaultValue;
  return v;
}

// The case's time with `family` at `values` on `device`; 0 when the device refuses them (a
// work-group too large, say).
double timeWith(const BenchCase& c, Device& device, const TunableFamily& family, const TunedValues& values) {
  const TuningOverride override(family.name, values);
  try {
    const Prepared p = c.prepare(&device);
    return timeCalls(p.call, kRepetitions, kMinSeconds).seconds;
  } catch (const cl::Error& e) {
    std::printf("    refused by the device: %s (%s)\n", e.what(), clErrorName(e.err()));
  } catch (const Error& e) {
    std::printf("    refused: %s\n", e.what());
  }
  return 0;
}

void tuneTarget(const TuneTarget& target, const BenchCase& c, Device& device, TunedValues& current,
                std::vector<TuneResult>& out) {
  for (const std::string& name : target.parameters) {
    const TuningParameter& p = *std::find_if(target.family.parameters.begin(), target.family.parameters.end(),
                                             [&](const TuningParameter& q) { return q.name == name; });
    TuneResult r{device.info().name, target.family.name, name, p.defaultValue, current[name], 0, 0};
    std::vector<std::pair<long, double>> timed;
    for (long candidate : p.candidates) {
      TunedValues values = current;
      values[name] = candidate;
      const double s = timeWith(c, device, target.family, values);
      std::printf("  %s.%s = %-4ld %s %8.3f ms\n", target.family.name.c_str(), name.c_str(), candidate,
                  c.name().c_str(), 1e3 * s);
      std::fflush(stdout);
      if (candidate == p.defaultValue) r.defaultSeconds = s;
      if (candidate == current[name]) r.bestSeconds = s;
      if (s > 0) timed.emplace_back(candidate, s);
    }
    for (const auto& [candidate, s] : timed)
      if (r.bestSeconds <= 0 || s < kMargin * r.bestSeconds) {
        r.bestSeconds = s;
        r.best = candidate;
      }
    current[name] = r.best;
    out.push_back(r);
  }
}

// Default time / tuned time of the case, alternating the two settings (so that a drift of the
// machine's speed touches both alike); the median of the ratios.
double speedup(const BenchCase& c, Device& device, const TunableFamily& family, const TunedValues& tuned) {
  std::vector<double> ratios;
  for (int round = 0; round < 3; ++round) {
    const double base = timeWith(c, device, family, defaultsOf(family));
    const double best = timeWith(c, device, family, tuned);
    if (base > 0 && best > 0) ratios.push_back(base / best);
  }
  if (ratios.empty()) return 0;
  std::sort(ratios.begin(), ratios.end());
  return ratios[ratios.size() / 2];
}
}  // namespace

TuneReport tuneDevices(const SuiteOptions& options, const std::vector<BenchCase>& cases) {
  const TuneTarget targets[] = {{warpTuning(), {"GATHER_LOCAL"}, "gather/720x940"},
                                {warpTuning(), {"SPLAT_LOCAL"}, "splat/720x940"},
                                {uvoptTuning(), {"LOCAL", "BIN", "BIN_RUN", "BIN_LOCAL"}, "uvopt_step/720x940"}};
  TuneReport report;
  for (auto& device : openDevices(effectiveDeviceSpec(options.devices))) {
    std::printf("tuning %s (%s)\n", device->info().name.c_str(), device->info().platform.c_str());
    TuningDatabase db;
    for (const TuneTarget& t : targets) {
      TunedValues& current = db[t.family.name];
      if (current.empty()) current = defaultsOf(t.family);
      tuneTarget(t, caseNamed(cases, t.caseName), *device, current, report.parameters);
    }
    writeTuning(device->info(), db);
    std::printf("wrote %s\n", tuningFile(device->info()).c_str());
    const double s = speedup(caseNamed(cases, "uvopt_step/720x940"), *device, uvoptTuning(), db["uvopt"]);
    std::printf("uvopt_step/720x940: tuned %.2fx the defaults' speed (median of 3 alternations)\n", s);
    report.uvoptSpeedups.push_back(s);
  }
  std::printf("\n%-44s %-24s %8s %8s %12s %12s\n", "device", "parameter", "default", "best", "default ms", "best ms");
  for (const TuneResult& r : report.parameters)
    std::printf("%-44.44s %-24s %8ld %8ld %12.3f %12.3f\n", r.device.c_str(), (r.family + "." + r.parameter).c_str(),
                r.defaultValue, r.best, 1e3 * r.defaultSeconds, 1e3 * r.bestSeconds);
  return report;
}

}  // namespace tuv::bench
