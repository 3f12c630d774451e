#pragma once
// A thin layer over the OpenCL C++ bindings: device discovery and selection, one context and
// in-order queue per device, and program builds through a per-process and an on-disk cache.
#include <algorithm>
#include <cstdint>
#include <initializer_list>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <CL/opencl.hpp>

namespace tuv {

// The name of an OpenCL error code, e.g. -5 -> "CL_OUT_OF_RESOURCES".
const char* clErrorName(int code);
// A readable one-line description of any exception, OpenCL ones included ("clFoo failed:
// CL_OUT_OF_RESOURCES (-5)").
std::string describe(const std::exception& e);

struct DeviceInfo {
  int index = 0;           // position in the list of all devices, over all platforms
  std::string platform;    // platform name
  std::string name;        // device name
  std::string type;        // "gpu", "cpu", "accelerator" or "other"
  std::string driver;      // driver version
  std::string version;     // OpenCL version of the device
  std::string clcVersion;  // OpenCL C version
  unsigned computeUnits = 0;
  uint64_t globalMemory = 0;   // bytes
  uint64_t maxAllocation = 0;  // bytes one buffer may hold
  unsigned floatVector = 1;    // CL_DEVICE_NATIVE_VECTOR_WIDTH_FLOAT
};

// Which of `devices` a spec selects: "all", "cpu", "gpu", a list of indices ("0,2", "1-3"),
// or a case-insensitive substring of the platform or device name. Throws UsageError when the
// spec is malformed or selects nothing.
std::vector<int> selectDevices(const std::vector<DeviceInfo>& devices, const std::string& spec);

// The spec in force: the flag when given, else $TUV_DEVICES, else "all".
std::string effectiveDeviceSpec(const std::string& flag);
// The devices the flag (or $TUV_DEVICES) selects, described.
std::vector<DeviceInfo> selectedDevices(const std::string& flag);

class Device {
 public:
  Device(cl::Device device, DeviceInfo info);
  const DeviceInfo& info() const { return info_; }
  cl::Context& context() { return context_; }
  cl::CommandQueue& queue() { return queue_; }
  cl::Device& device() { return device_; }
  // A kernel from kernels/<file>, built (or fetched from the caches) with `options`.
  cl::Kernel kernel(const std::string& file, const std::string& name, const std::string& options = "");
  cl::Program program(const std::string& file, const std::string& options = "");

 private:
  cl::Device device_;
  DeviceInfo info_;
  cl::Context context_;
  cl::CommandQueue queue_;
  std::mutex mutex_;
  std::map<std::string, cl::Program> programs_;  // the per-process cache, keyed by file + options
};

// All devices over all platforms (an empty list when there is no OpenCL platform).
std::vector<DeviceInfo> listDevices();
// Opens the devices a spec selects; throws UsageError for a bad spec, Error when none exist.
std::vector<std::shared_ptr<Device>> openDevices(const std::string& spec);

// The on-disk program cache: $TUV_CACHE_DIR, else $XDG_CACHE_HOME/tuv/kernels, else
// ~/.cache/tuv/kernels; TUV_CACHE_DIR=off disables it.
namespace program_cache {
std::string directory();
// The file that holds (or would hold) the binary for this source and options on `device`.
std::string entryPath(const DeviceInfo& device, const std::string& source, const std::string& options);
// What names a device in the cache's keys: platform, name, driver and version.
std::string deviceIdentity(const DeviceInfo& device);
// A JSON file kept beside the binaries, "<directory>/<kind>-<hash of key>.json" ("" when the
// cache is off): tuv bench's measured limits and the tuning databases.
std::string sideFile(const std::string& kind, const std::string& key);
}  // namespace program_cache

// A constant that host and kernel share, defined once on the host and handed to the OpenCL
// compiler as -DNAME=value (the kernels #error when one is missing).
struct KernelDefine {
  const char* name;
  long value;
};
// The build options "-DNAME=value ..." for `defines`, in order. They are part of both program
// caches' keys (Device::program), so a changed constant never picks up a stale binary.
std::string buildOptions(std::initializer_list<KernelDefine> defines);

// Round `n` up to a multiple of `multiple`.
inline size_t roundUp(size_t n, size_t multiple) { return (n + multiple - 1) / multiple * multiple; }

// Sets a kernel's arguments index, index + 1, ... in order; returns the next index.
template <class... Args>
cl_uint setArgsFrom(cl::Kernel& kernel, cl_uint index, const Args&... args) {
  (kernel.setArg(index++, args), ...);
  return index;
}

// Sets a kernel's arguments 0, 1, 2, ... in order.
template <class... Args>
void setArgs(cl::Kernel& kernel, const Args&... args) {
  setArgsFrom(kernel, 0, args...);
}

// Enqueues a 1D kernel over at least n work-items, in groups of `local` (a fixed size: PoCL
// compiles once per local size); the kernels check their bounds.
inline cl::Event launch(cl::CommandQueue& queue, cl::Kernel& kernel, size_t n, size_t local) {
  cl::Event done;
  queue.enqueueNDRangeKernel(kernel, cl::NullRange, cl::NDRange(roundUp(std::max<size_t>(n, 1), local)),
                             cl::NDRange(local), nullptr, &done);
  return done;
}

// The same over an n0 x n1 grid in groups of local0 x local1.
inline cl::Event launch2d(cl::CommandQueue& queue, cl::Kernel& kernel, size_t n0, size_t n1, size_t local0,
                          size_t local1) {
  cl::Event done;
  queue.enqueueNDRangeKernel(
      kernel, cl::NullRange,
      cl::NDRange(roundUp(std::max<size_t>(n0, 1), local0), roundUp(std::max<size_t>(n1, 1), local1)),
      cl::NDRange(local0, local1), nullptr, &done);
  return done;
}

// The same over an n0 x n1 x n2 grid in groups of local0 x local1 x 1.
inline cl::Event launch3d(cl::CommandQueue& queue, cl::Kernel& kernel, size_t n0, size_t n1, size_t n2, size_t local0,
                          size_t local1) {
  cl::Event done;
  queue.enqueueNDRangeKernel(
      kernel, cl::NullRange,
      cl::NDRange(roundUp(std::max<size_t>(n0, 1), local0), roundUp(std::max<size_t>(n1, 1), local1), n2),
      cl::NDRange(local0, local1, 1), nullptr, &done);
  return done;
}

}  // namespace tuv
