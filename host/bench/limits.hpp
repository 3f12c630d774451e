#pragma once
// The limits `tuv bench` measures each kernel against: a device's (or the host's) streaming
// bandwidth and single-precision FMA rate, measured by the suite itself. clpeak's kernels
// vectorise badly on PoCL, so its figures sit far below what the cores do; these kernels
// (kernels/bench_limits.cl) are written the way PoCL vectorises, and the host's limits come
// from plain C++ on every core, so the two can be compared.
#include <algorithm>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "host/runtime/opencl.hpp"

namespace tuv::bench {

struct Limits {
  double copyGBs = 0;    // a[i] = b[i]: bytes read + written per second, 1e9
  double triadGBs = 0;   // a[i] = b[i] + s c[i]
  double fmaGFlops = 0;  // independent FMA chains: 2 flops per FMA, 1e9 per second
  // The same in scalar work-items, as the kernels are written (what PoCL makes of them); 0 for
  // the host.
  double scalarFmaGFlops = 0;
  double bandwidthGBs() const { return std::max(copyGBs, triadGBs); }
};

// Measured now: the best of several runs (and, for the FMA chain, of several chain counts and
// work-group sizes), after a warm-up.
Limits measureDeviceLimits(Device& device);
Limits measureHostLimits();  // std::thread on every core

// A device's limits from the cache ($TUV_CACHE_DIR: limits-<key>.json, keyed by platform,
// device, driver and version), measured and stored when missing, unreadable or `remeasure`.
Limits deviceLimits(Device& device, bool remeasure = false);
Limits hostLimits(bool remeasure = false);  // the same for the host (keyed by its CPU model)

// The limit kernels on small inputs, for their test against a C++ reference: copy(b),
// triad(b, c, s) = b + s c, and per work-item the sum of `chains` FMA chains of `width` lanes
// after `iterations` steps (work-group size 1, so any count of items).
struct LimitKernelOutputs {
  std::vector<float> copy, triad, fma;
};
LimitKernelOutputs runLimitKernels(Device& device, const std::vector<float>& b, const std::vector<float>& c, float s,
                                   size_t fmaItems, int iterations, int chains, int width);

// The limits as JSON fields (the cache entry's and tuv bench's report's); from JSON throws
// InputError naming `file` for a missing, non-finite or non-positive figure.
nlohmann::json limitsToJson(const Limits& limits);
Limits limitsFromJson(const nlohmann::json& j, const std::string& file);

// The host's CPU ("model name" of /proc/cpuinfo).
std::string hostCpuModel();

// The cache entry's format (JSON); parse throws InputError naming `file` for bad content.
std::string limitsJson(const Limits& limits, const std::string& key);
Limits parseLimits(const std::string& text, const std::string& key, const std::string& file);

}  // namespace tuv::bench
