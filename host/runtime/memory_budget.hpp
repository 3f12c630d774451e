#pragma once
// Whether a job fits in memory, checked before it starts rather than found out by the kernel's
// OOM killer or a CL_INVALID_BUFFER_SIZE half-way. A job estimates what one worker (a device,
// or a CPU thread) holds at once from the sizes that drive it (atlas texels, frame pixels), with
// bytes per texel and per pixel measured as peak resident memory on PoCL (docs/ARCHITECTURE.md);
// the estimate is checked against the host's room and each device's memory and largest buffer.
#include <cstdint>
#include <string>
#include <vector>

#include "host/runtime/opencl.hpp"

namespace tuv {

struct MemoryNeed {
  std::string job;             // "texture"
  std::string cause;           // what sets it, as the user gave it, plural: "--tile 2048 and 512x512 frames"
  uint64_t perWorker = 0;      // bytes one worker holds, host and device together
  uint64_t largestBuffer = 0;  // its largest device buffer
  // `texels` and `pixels` at the job's measured bytes per texel and per pixel.
  static uint64_t estimate(double bytesPerTexel, int64_t texels, double bytesPerPixel, int64_t pixels);
};

// The host memory a job may use: the least of MemAvailable (/proc/meminfo), the room left under
// this process's cgroup limit (a SLURM job's --mem), its address-space limit (ulimit -v), and
// $TUV_MEMORY_LIMIT (bytes, or with K, M,
// G); `source` says which. UsageError for a malformed $TUV_MEMORY_LIMIT.
uint64_t hostMemoryAvailable(std::string* source = nullptr);

// Throws UsageError when `need` does not fit: `devices.size() + cpuWorkers` workers on the host
// (each counted whole: a GPU's worker keeps its frames and results on the host too), or one
// worker on any device (its memory, its largest buffer). `hostRoom` as hostMemoryAvailable()
// gives it.
void requireMemory(const MemoryNeed& need, const std::vector<DeviceInfo>& devices, int cpuWorkers, uint64_t hostRoom,
                   const std::string& hostSource);
// The same against this host's room.
void requireMemory(const MemoryNeed& need, const std::vector<DeviceInfo>& devices, int cpuWorkers = 0);

}  // namespace tuv
