#pragma once
// `tuv bench --tune`: each tunable family (host/runtime/tuning.hpp) searched on each device,
// one parameter at a time with the others at their best so far, timed on its bench cases (the
// warps and the UV-optimization step at 720x940 and 1920x1080, the GEMM tile on both Conv2d
// cases); the best values go into the device's tuning database. Then the UV-optimization step and
// the convolutions with the defaults and with the tuned values, alternately in the same run.
#include <map>
#include <string>
#include <vector>

#include "host/bench/suite.hpp"

namespace tuv::bench {

struct TuneResult {
  std::string device, family, parameter;
  long defaultValue = 0, best = 0;
  double defaultSeconds = 0, bestSeconds = 0;  // of the case the parameter was tuned on
};

struct TuneReport {
  std::vector<TuneResult> parameters;
  // Per family ("uvopt", "gemm"), per device: the default time / the tuned time of its cases.
  std::map<std::string, std::vector<double>> speedups;
};

TuneReport tuneDevices(const SuiteOptions& options, const std::vector<BenchCase>& cases);

}  // namespace tuv::bench
