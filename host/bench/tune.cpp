#include "host/bench/tune.hpp"

#include <algorithm>
#include <cstdio>

#include "host/core/errors.hpp"
#include "host/nn/gemm.hpp"
#include "host/optimize/optimizer.hpp"
#include "host/runtime/tuning.hpp"
#include "host/warp/warp.hpp"

namespace tuv::bench {

namespace {
// Which cases each parameter is timed on (the sum of their times is what it minimises).
struct TuneTarget {
  TunableFamily family;
  std::vector<std::string> parameters;
  std::vector<std::string> caseNames;
};

// The targets on `device`: the families' defaults may depend on it (the GEMM tile does).
std::vector<TuneTarget> targetsOf(const DeviceInfo& device) {
  return {{warpTuning(), {"GATHER_LOCAL"}, {"gather/720x940", "gather/1920x1080"}},
          {warpTuning(), {"SPLAT_LOCAL"}, {"splat/720x940", "splat/1920x1080"}},
          {uvoptTuning(), {"LOCAL", "BIN", "BIN_RUN", "BIN_LOCAL"}, {"uvopt_step/720x940", "uvopt_step/1920x1080"}},
          // The tile's shape first (vector width, then rows and vectors for the registers), then its work-groups.
          {gemmTuning(device),
           {"VECTOR", "TILE_ROWS", "TILE_VECTORS", "GROUPS"},
           {"conv_packed/cpu_32x32_3x3_32x32_b32", "conv_packed/paper_128x128_7x7_32x32_b32"}}};
}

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

// The cases' total time with `family` at `values` on `device`; 0 when the device refuses them (a
// work-group too large, say).
double timeWith(const std::vector<const BenchCase*>& cases, Device& device, const TunableFamily& family,
                const TunedValues& values) {
  const TuningOverride override(family.name, values);
  double total = 0;
  try {
    for (const BenchCase* c : cases) {
      const Prepared p = c->prepare(&device);
      total += timeCalls(p.call, kRepetitions, kMinSeconds).seconds;
    }
    return total;
  } catch (const cl::Error& e) {
    std::printf("    refused by the device: %s (%s)\n", e.what(), clErrorName(e.err()));
  } catch (const Error& e) {
    std::printf("    refused: %s\n", e.what());
  }
  return 0;
}

std::string namesOf(const std::vector<const BenchCase*>& cases) {
  std::string names;
  for (const BenchCase* c : cases) names += (names.empty() ? "" : " + ") + c->name();
  return names;
}

void tuneTarget(const TuneTarget& target, const std::vector<const BenchCase*>& c, Device& device, TunedValues& current,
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
                  namesOf(c).c_str(), 1e3 * s);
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

// Default time / tuned time of the cases, alternating the two settings (so that a drift of the
// machine's speed touches both alike); the median of the ratios.
double speedup(const std::vector<const BenchCase*>& cases, Device& device, const TunableFamily& family,
               const TunedValues& tuned) {
  std::vector<double> ratios;
  for (int round = 0; round < 3; ++round) {
    const double base = timeWith(cases, device, family, defaultsOf(family));
    const double best = timeWith(cases, device, family, tuned);
    if (base > 0 && best > 0) ratios.push_back(base / best);
  }
  if (ratios.empty()) return 0;
  std::sort(ratios.begin(), ratios.end());
  return ratios[ratios.size() / 2];
}
}  // namespace

TuneReport tuneDevices(const SuiteOptions& options, const std::vector<BenchCase>& cases) {
  TuneReport report;
  for (auto& device : openDevices(effectiveDeviceSpec(options.devices))) {
    std::printf("tuning %s (%s)\n", device->info().name.c_str(), device->info().platform.c_str());
    const std::vector<TuneTarget> targets = targetsOf(device->info());
    auto casesOf = [&](const TuneTarget& t) {
      std::vector<const BenchCase*> named;
      for (const std::string& name : t.caseNames) named.push_back(&caseNamed(cases, name));
      return named;
    };
    TuningDatabase db;
    for (const TuneTarget& t : targets) {
      TunedValues& current = db[t.family.name];
      if (current.empty()) current = defaultsOf(t.family);
      tuneTarget(t, casesOf(t), *device, current, report.parameters);
    }
    writeTuning(device->info(), db);
    std::printf("wrote %s\n", tuningFile(device->info()).c_str());
    for (const TuneTarget& t : {targets[2], targets[3]}) {  // the UV-optimization step and the GEMM tile
      const double s = speedup(casesOf(t), *device, t.family, db[t.family.name]);
      std::printf("%s: tuned %.2fx the defaults' speed (median of 3 alternations)\n", namesOf(casesOf(t)).c_str(), s);
      report.speedups[t.family.name].push_back(s);
    }
  }
  std::printf("\n%-44s %-24s %8s %8s %12s %12s\n", "device", "parameter", "default", "best", "default ms", "best ms");
  for (const TuneResult& r : report.parameters)
    std::printf("%-44.44s %-24s %8ld %8ld %12.3f %12.3f\n", r.device.c_str(), (r.family + "." + r.parameter).c_str(),
                r.defaultValue, r.best, 1e3 * r.defaultSeconds, 1e3 * r.bestSeconds);
  return report;
}

}  // namespace tuv::bench
