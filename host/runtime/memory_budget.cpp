#include "host/runtime/memory_budget.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <sys/resource.h>

#include "host/core/errors.hpp"

namespace tuv {

namespace {
std::string gigabytes(uint64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f GB", bytes / 1e9);
  return buf;
}

// The first number in a file ("max" or a missing file: none).
bool readNumber(const std::string& file, uint64_t& value) {
  std::ifstream in(file);
  std::string word;
  if (!(in >> word) || word.find_first_not_of("0123456789") != std::string::npos) return false;
  value = std::stoull(word);
  return true;
}

uint64_t memAvailable() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  uint64_t kb = 0;
  std::string unit;
  while (in >> key >> kb >> unit)
    if (key == "MemAvailable:") return kb * 1024;
  return UINT64_MAX;
}

// The room under this process's memory cgroup (v2, then v1), looked for at its own path and at
// the mount's root (inside a container the root is the process's own group).
uint64_t cgroupRoom() {
  std::ifstream in("/proc/self/cgroup");
  std::string line, v2, v1;
  while (std::getline(in, line)) {
    if (line.rfind("0::", 0) == 0) v2 = line.substr(3);
    const size_t at = line.find(":memory:");
    if (at != std::string::npos) v1 = line.substr(at + 8);
  }
  uint64_t room = UINT64_MAX;
  auto consider = [&](const std::string& limitFile, const std::string& usageFile) {
    uint64_t limit = 0, usage = 0;
    if (readNumber(limitFile, limit) && limit < (uint64_t(1) << 60) && readNumber(usageFile, usage))
      room = std::min(room, limit > usage ? limit - usage : 0);
  };
  for (const std::string& dir : {"/sys/fs/cgroup" + v2, std::string("/sys/fs/cgroup")})
    consider(dir + "/memory.max", dir + "/memory.current");
  for (const std::string& dir : {"/sys/fs/cgroup/memory" + v1, std::string("/sys/fs/cgroup/memory")})
    consider(dir + "/memory.limit_in_bytes", dir + "/memory.usage_in_bytes");
  return room;
}

// The room under this process's address-space limit (ulimit -v, prlimit --as), which a failed
// allocation inside the OpenCL driver meets as an abort rather than an error.
uint64_t addressSpaceRoom() {
  rlimit limit{};
  if (getrlimit(RLIMIT_AS, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return UINT64_MAX;
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    uint64_t kb = 0;
    if (key == "VmSize:" && in >> kb) return limit.rlim_cur > kb * 1024 ? limit.rlim_cur - kb * 1024 : 0;
    in.ignore(1 << 20, '\n');
  }
  return limit.rlim_cur;
}

// "8G", "512M", "1000000": bytes; UsageError naming the variable otherwise.
uint64_t parseBytes(const std::string& text) {
  const std::string bad = "TUV_MEMORY_LIMIT=" + text + ": give bytes, or a number with K, M or G (such as 8G)";
  size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    throw UsageError(bad);
  }
  const std::string unit = text.substr(used);
  const double scale = unit == "" ? 1 : unit == "K" ? 1e3 : unit == "M" ? 1e6 : unit == "G" ? 1e9 : -1;
  if (scale < 0 || !std::isfinite(value) || value <= 0 || value * scale > 1e18) throw UsageError(bad);
  return static_cast<uint64_t>(value * scale);
}
}  // namespace

uint64_t MemoryNeed::estimate(double bytesPerTexel, int64_t texels, double bytesPerPixel, int64_t pixels) {
  return static_cast<uint64_t>(bytesPerTexel * double(texels) + bytesPerPixel * double(pixels));
}

uint64_t hostMemoryAvailable(std::string* source) {
  uint64_t room = memAvailable();
  std::string from = "available on this host";
  const uint64_t group = cgroupRoom();
  if (group < room) room = group, from = "left under this job's memory limit (cgroup)";
  const uint64_t space = addressSpaceRoom();
  if (space < room) room = space, from = "left under this process's address-space limit (ulimit -v)";
  if (const char* limit = std::getenv("TUV_MEMORY_LIMIT"); limit && *limit) {
    const uint64_t own = parseBytes(limit);
    if (own < room) room = own, from = "allowed by TUV_MEMORY_LIMIT";
  }
  if (source) *source = from;
  return room;
}

void requireMemory(const MemoryNeed& need, const std::vector<DeviceInfo>& devices, int cpuWorkers, uint64_t hostRoom,
                   const std::string& hostSource) {
  const std::string intro = need.job + ": " + need.cause + " need about ";
  for (const DeviceInfo& d : devices) {
    if (d.maxAllocation > 0 && need.largestBuffer > d.maxAllocation)
      throw UsageError(intro + gigabytes(need.largestBuffer) + " in one buffer; " + d.name + " allows " +
                       gigabytes(d.maxAllocation) + " (a smaller size, or another device)");
    if (d.globalMemory > 0 && need.perWorker > d.globalMemory)
      throw UsageError(intro + gigabytes(need.perWorker) + " on " + d.name + ", which has " +
                       gigabytes(d.globalMemory) + " (a smaller size, or another device)");
  }
  const size_t workers = devices.size() + static_cast<size_t>(std::max(cpuWorkers, 0));
  const double total = double(need.perWorker) * double(std::max<size_t>(workers, 1));
  if (total > double(hostRoom)) {
    std::ostringstream why;
    why << intro << gigabytes(static_cast<uint64_t>(total));
    if (workers > 1) why << " (" << gigabytes(need.perWorker) << " for each of " << workers << " workers)";
    why << ", and " << gigabytes(hostRoom) << " is " << hostSource << " (a smaller size"
        << (workers > 1 ? ", fewer --devices" : "") << ", or set TUV_MEMORY_LIMIT if this is wrong)";
    throw UsageError(why.str());
  }
}

void requireMemory(const MemoryNeed& need, const std::vector<DeviceInfo>& devices, int cpuWorkers) {
  std::string source;
  const uint64_t room = hostMemoryAvailable(&source);
  requireMemory(need, devices, cpuWorkers, room, source);
}

}  // namespace tuv
