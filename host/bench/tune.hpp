#pragma once
// `tuv bench --tune`: each tunable family (host/runtime/tuning.hpp) searched on each device,
// one parameter at a time with the others at their best so far, timed on its bench case at
// 720x940; the best values go into the device's tuning database. Then the UV-optimization step
// at 720x940 with the defaults and with the tuned values, alternately in the same run.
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
  std::vector<double> uvoptSpeedups;  // per device: default time / tuned time of uvopt_step/720x940
};

TuneReport tuneDevices(const SuiteOptions& options, const std::vector<BenchCase>& cases);

}  // namespace tuv::bench
