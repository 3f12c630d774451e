#pragma once
// The per-device tuning database, after CLBlast's: for each kernel family, the values of its
// tunable build constants (work-group sizes, pixels per work-item, bin sizes) that `tuv bench
// --tune` chose on that device, in <cache>/tuning-<key>.json beside the compiled kernels (keyed
// by platform, device, driver and version). A family declares its parameters with their
// defaults and the values the tuner may try; a device with no entry runs with the defaults.
#include <map>
#include <string>
#include <vector>

#include "host/runtime/opencl.hpp"

namespace tuv {

struct TuningParameter {
  std::string name;              // the kernel's -D constant, e.g. "GATHER_LOCAL"
  long defaultValue;             // what an untuned device runs with
  std::vector<long> candidates;  // the search space (the default among them)
};

struct TunableFamily {
  std::string name;  // "warp", "uvopt"
  std::vector<TuningParameter> parameters;
};

using TunedValues = std::map<std::string, long>;            // parameter -> value
using TuningDatabase = std::map<std::string, TunedValues>;  // family -> its values

// The values `family` runs with on `device`: an override in force, else the device's database,
// else the defaults. InputError naming the database file for a value outside the candidates.
TunedValues tunedValues(const DeviceInfo& device, const TunableFamily& family);

// The database file of a device ("" when the cache is off), read (cached per process; a
// missing file is an empty database) and written (atomically; the process cache follows).
std::string tuningFile(const DeviceInfo& device);
TuningDatabase readTuning(const DeviceInfo& device);
void writeTuning(const DeviceInfo& device, const TuningDatabase& database);

// The file's format; parse throws InputError naming `file`.
std::string tuningJson(const TuningDatabase& database, const std::string& key);
TuningDatabase parseTuning(const std::string& text, const std::string& key, const std::string& file);
std::string tuningKey(const DeviceInfo& device);

// For the tuner: while one is alive, `family` runs with `values` in this process (every device).
class TuningOverride {
 public:
  TuningOverride(const std::string& family, const TunedValues& values);
  ~TuningOverride();
  TuningOverride(const TuningOverride&) = delete;
  TuningOverride& operator=(const TuningOverride&) = delete;

 private:
  std::string family_;
};

}  // namespace tuv
