#include "host/bench/limits.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "host/bench/suite.hpp"
#include "host/core/errors.hpp"
#include "host/core/files.hpp"
#include "host/core/parallel.hpp"
#include "host/core/timing.hpp"

namespace tuv::bench {

namespace {
constexpr int kRuns = 5;                   // the best of these is the limit
constexpr size_t kStreamFloats = 1 << 24;  // 64 MiB per array: larger than every frame buffer we stream
constexpr double kFmaCallSeconds = 0.05;   // an FMA call long enough to time, past PoCL's thread wake-ups

// The best (shortest) of kRuns calls of `call`, after one untimed call.
double bestSeconds(const std::function<void()>& call) { return timeCalls(call, kRuns, 0).fastest; }

double deviceStream(Device& device, const std::string& name, size_t n, size_t local) {
  cl::Kernel kernel = device.kernel("bench_limits.cl", name, buildOptions({{"FMA_CHAINS", 1}, {"FMA_WIDTH", 1}}));
  auto& ctx = device.context();
  const std::vector<float> ones(n, 1.0f);
  cl::Buffer a(ctx, CL_MEM_READ_WRITE, n * 4),
      b(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, n * 4, const_cast<float*>(ones.data())),
      c(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, n * 4, const_cast<float*>(ones.data()));
  const bool triad = name == "limits_triad";
  if (triad)
    setArgs(kernel, a, b, c, 0.5f);
  else
    setArgs(kernel, a, b);
  const double s = bestSeconds([&] {
    launch(device.queue(), kernel, n, local);
    device.queue().finish();
  });
  return (triad ? 12.0 : 8.0) * double(n) / s * 1e-9;
}

double deviceFma(Device& device, int chains, int width, size_t local) {
  cl::Kernel kernel =
      device.kernel("bench_limits.cl", "limits_fma", buildOptions({{"FMA_CHAINS", chains}, {"FMA_WIDTH", width}}));
  // Eight work-groups a compute unit or more: with one or two, PoCL's scheduler left a core idle in
  // some runs (the AVX-512 EPYC's limit read 228 GFLOP/s in one, 435 in the next).
  const size_t items = roundUp(
      size_t(std::max(1u, device.info().computeUnits)) * std::max<size_t>(8 * local, width == 1 ? 1024 : 64), local);
  cl::Buffer out(device.context(), CL_MEM_WRITE_ONLY, items * 4);
  auto run = [&](int iterations) {
    setArgs(kernel, out, iterations);
    launch(device.queue(), kernel, items, local);
    device.queue().finish();
  };
  run(16);  // builds the work-group function for this local size
  int iterations = 64;
  for (;;) {  // long enough to time, short enough for a slow device
    const auto t0 = Clock::now();
    run(iterations);
    if (secondsSince(t0) >= kFmaCallSeconds || iterations >= (1 << 24)) break;
    iterations *= 2;
  }
  const double s = bestSeconds([&] { run(iterations); });
  return 2.0 * chains * width * double(iterations) * double(items) / s * 1e-9;
}

// The host's FMA loop: kHostChains independent chains of 16 lanes in GCC vectors (enough to
// hide the FMA latency on two ports). The project builds for the baseline x86-64, which has no
// FMA, so the loops are compiled again for AVX-512 and AVX2 + FMA and chosen by what the CPU has.
using Lanes = float __attribute__((vector_size(64)));
constexpr int kHostChains = 12;

__attribute__((always_inline)) inline float fmaLoop(long iterations) {
  Lanes x[kHostChains];
  for (int k = 0; k < kHostChains; ++k)
    for (int l = 0; l < 16; ++l) x[k][l] = float(k * 16 + l) * 1e-3f;
  const Lanes m = Lanes{} + 0.9999f, c = Lanes{} + 1e-4f;
  for (long i = 0; i < iterations; ++i)
    for (int k = 0; k < kHostChains; ++k) x[k] = x[k] * m + c;  // contracted to FMA where the target has it
  float s = 0;
  for (int k = 0; k < kHostChains; ++k)
    for (int l = 0; l < 16; ++l) s += x[k][l];
  return s;
}
__attribute__((always_inline)) inline void triadLoop(float* a, const float* b, const float* c, size_t n) {
  for (size_t i = 0; i < n; ++i) a[i] = b[i] + 0.5f * c[i];
}

__attribute__((target("avx512f,fma"))) float fmaAvx512(long n) { return fmaLoop(n); }
__attribute__((target("avx2,fma"))) float fmaAvx2(long n) { return fmaLoop(n); }
__attribute__((target("avx512f,fma"))) void triadAvx512(float* a, const float* b, const float* c, size_t n) {
  triadLoop(a, b, c, n);
}
__attribute__((target("avx2,fma"))) void triadAvx2(float* a, const float* b, const float* c, size_t n) {
  triadLoop(a, b, c, n);
}

enum class Isa { Avx512, Avx2, Baseline };
Isa hostIsa() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("fma")) return Isa::Avx512;
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return Isa::Avx2;
  return Isa::Baseline;
}

float hostFmaLoop(long iterations) {
  static const Isa isa = hostIsa();
  return isa == Isa::Avx512 ? fmaAvx512(iterations) : isa == Isa::Avx2 ? fmaAvx2(iterations) : fmaLoop(iterations);
}
void hostTriadSlice(float* a, const float* b, const float* c, size_t n) {
  static const Isa isa = hostIsa();
  isa == Isa::Avx512 ? triadAvx512(a, b, c, n) : isa == Isa::Avx2 ? triadAvx2(a, b, c, n) : triadLoop(a, b, c, n);
}

// The limits `key` names, from its cache file, or measured and stored.
template <class Measure>
Limits cachedLimits(const std::string& key, bool remeasure, Measure&& measure) {
  const std::string file = program_cache::sideFile("limits", key);
  if (!remeasure && !file.empty() && fs::exists(file)) {
    try {
      return parseLimits(readFile(file), key, file);
    } catch (const InputError& e) {
      std::fprintf(stderr, "tuv: %s: measuring again\n", e.what());
    }
  }
  const Limits limits = measure();
  if (!file.empty()) {
    fs::create_directories(fs::path(file).parent_path());
    writeFileAtomic(file, limitsJson(limits, key));
  }
  return limits;
}
}  // namespace

std::string hostCpuModel() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

Limits measureDeviceLimits(Device& device) {
  Limits l;
  const size_t n = std::min<size_t>(kStreamFloats, device.info().maxAllocation / 4);
  for (size_t local : {64, 256}) {
    l.copyGBs = std::max(l.copyGBs, deviceStream(device, "limits_copy", n, local));
    l.triadGBs = std::max(l.triadGBs, deviceStream(device, "limits_triad", n, local));
    for (int chains : {4, 8, 16}) {
      l.scalarFmaGFlops = std::max(l.scalarFmaGFlops, deviceFma(device, chains, 1, local));
      l.fmaGFlops = std::max(l.fmaGFlops, deviceFma(device, chains, 16, local));
    }
  }
  l.fmaGFlops = std::max(l.fmaGFlops, l.scalarFmaGFlops);
  return l;
}

LimitKernelOutputs runLimitKernels(Device& device, const std::vector<float>& b, const std::vector<float>& c, float s,
                                   size_t fmaItems, int iterations, int chains, int width) {
  auto& ctx = device.context();
  auto& q = device.queue();
  const size_t n = b.size();
  cl::Buffer a(ctx, CL_MEM_READ_WRITE, n * 4),
      bb(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, n * 4, const_cast<float*>(b.data())),
      cc(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, n * 4, const_cast<float*>(c.data())),
      out(ctx, CL_MEM_WRITE_ONLY, fmaItems * 4);
  const std::string stream = buildOptions({{"FMA_CHAINS", 1}, {"FMA_WIDTH", 1}});
  LimitKernelOutputs o{std::vector<float>(n), std::vector<float>(n), std::vector<float>(fmaItems)};
  cl::Kernel copy = device.kernel("bench_limits.cl", "limits_copy", stream);
  setArgs(copy, a, bb);
  launch(q, copy, n, 1);
  q.enqueueReadBuffer(a, CL_TRUE, 0, n * 4, o.copy.data());
  cl::Kernel triad = device.kernel("bench_limits.cl", "limits_triad", stream);
  setArgs(triad, a, bb, cc, s);
  launch(q, triad, n, 1);
  q.enqueueReadBuffer(a, CL_TRUE, 0, n * 4, o.triad.data());
  cl::Kernel fma =
      device.kernel("bench_limits.cl", "limits_fma", buildOptions({{"FMA_CHAINS", chains}, {"FMA_WIDTH", width}}));
  setArgs(fma, out, iterations);
  launch(q, fma, fmaItems, 1);
  q.enqueueReadBuffer(out, CL_TRUE, 0, fmaItems * 4, o.fma.data());
  return o;
}

Limits measureHostLimits() {
  const unsigned threads = std::max(1u, std::thread::hardware_concurrency());
  Limits l;
  std::vector<float> a(kStreamFloats), b(kStreamFloats, 1.0f), c(kStreamFloats, 1.0f);
  const size_t slice = (kStreamFloats + threads - 1) / threads;
  auto range = [&](size_t t) { return std::pair{t * slice, std::min(kStreamFloats, (t + 1) * slice)}; };
  const double copy = bestSeconds([&] {
    onThreads(threads, [&](size_t t) {
      const auto [from, to] = range(t);
      std::copy(b.begin() + from, b.begin() + to, a.begin() + from);
    });
  });
  const double triad = bestSeconds([&] {
    onThreads(threads, [&](size_t t) {
      const auto [from, to] = range(t);
      hostTriadSlice(a.data() + from, b.data() + from, c.data() + from, to - from);
    });
  });
  l.copyGBs = 8.0 * kStreamFloats / copy * 1e-9;
  l.triadGBs = 12.0 * kStreamFloats / triad * 1e-9;
  const long iterations = 1 << 20;
  std::vector<float> sink(threads);
  const double fma = bestSeconds([&] { onThreads(threads, [&](size_t t) { sink[t] = hostFmaLoop(iterations); }); });
  l.fmaGFlops = 2.0 * 16 * kHostChains * double(iterations) * threads / fma * 1e-9;
  return l;
}

Limits deviceLimits(Device& device, bool remeasure) {
  // 3: the FMA probe over eight work-groups a compute unit (an older cache may read half the rate).
  const std::string key = "limits/3\x1f" + program_cache::deviceIdentity(device.info());
  return cachedLimits(key, remeasure, [&] { return measureDeviceLimits(device); });
}

Limits hostLimits(bool remeasure) {
  const std::string key =
      "limits/2\x1fhost\x1f" + hostCpuModel() + "\x1f" + std::to_string(std::thread::hardware_concurrency());
  return cachedLimits(key, remeasure, measureHostLimits);
}

nlohmann::json limitsToJson(const Limits& l) {
  return {{"copy_GBs", l.copyGBs},
          {"triad_GBs", l.triadGBs},
          {"fma_GFLOPs", l.fmaGFlops},
          {"scalar_fma_GFLOPs", l.scalarFmaGFlops}};
}

Limits limitsFromJson(const nlohmann::json& j, const std::string& file) {
  Limits l;
  for (auto [name, value] : {std::pair{"copy_GBs", &l.copyGBs}, std::pair{"triad_GBs", &l.triadGBs},
                             std::pair{"fma_GFLOPs", &l.fmaGFlops}}) {
    if (!j.contains(name) || !j[name].is_number() || !std::isfinite(j[name].get<double>()) ||
        j[name].get<double>() <= 0)
      throw InputError(file, std::string(name) + " is missing or not a positive number");
    *value = j[name].get<double>();
  }
  if (!j.contains("scalar_fma_GFLOPs") || !j["scalar_fma_GFLOPs"].is_number() ||
      !(j["scalar_fma_GFLOPs"].get<double>() >= 0))
    throw InputError(file, "scalar_fma_GFLOPs is missing or negative");
  l.scalarFmaGFlops = j["scalar_fma_GFLOPs"].get<double>();
  return l;
}

std::string limitsJson(const Limits& l, const std::string& key) {
  nlohmann::json j = limitsToJson(l);
  j["key"] = key;
  return j.dump(1) + "\n";
}

Limits parseLimits(const std::string& text, const std::string& key, const std::string& file) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    throw InputError(file, "not JSON");
  }
  if (!j.is_object() || !j.contains("key") || !j["key"].is_string() || j["key"] != key)
    throw InputError(file, "not the limits of this device");
  return limitsFromJson(j, file);
}

}  // namespace tuv::bench
