#pragma once
// What the kernel benchmarks share: their device, manual timing after a warm-up, rate
// counters, and a console reporter that prints each kernel against its baseline (measured in
// the same run) after the table.
#include <benchmark/benchmark.h>

#include <chrono>
#include <functional>
#include <map>
#include <string>

#include "host/runtime/opencl.hpp"
#include "tests/support/device_fixture.hpp"

namespace tuv::bench {

// The device the benchmarks run on: the first that TUV_DEVICES (default all) selects.
inline Device& benchDevice() { return support::fixtureDevice(effectiveDeviceSpec("")); }

// Wall-clock time per call (what a caller waits for; `call` waits for its device itself),
// after one untimed call.
template <class Call>
void timeManually(benchmark::State& state, Call call) {
  support::warmUp(call);
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    call();
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
}

// A counter of `amount` (per iteration) per second, e.g. rate(state, "GB/s", bytes * 1e-9).
inline void rate(benchmark::State& state, const char* name, double amount) {
  state.counters[name] = benchmark::Counter(amount, benchmark::Counter::kIsIterationInvariantRate);
}

// Runs a reference script with Debian's /usr/bin/python3 (arguments after the script, shell-
// quoted by the caller) and returns the number on its "<key> <value>" line, or a negative number
// when it could not run (python3-torch missing, say); its error lines go to stderr.
double pythonReference(const std::string& script, const std::string& arguments, const std::string& key);

// Seconds per iteration of each run (the median when repetitions are asked for), by run name
// ("gather/256x256/manual_time").
using RunSeconds = std::map<std::string, double>;

// Runs the registered benchmarks; on the console, `summary` prints after the table.
int runBenchmarks(int argc, char** argv, const std::function<void(const RunSeconds&)>& summary);

}  // namespace tuv::bench
