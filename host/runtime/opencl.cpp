#include "host/runtime/opencl.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "host/core/errors.hpp"
#include "host/core/files.hpp"
#include "host/runtime/kernel_sources.hpp"

namespace tuv {

namespace {
// The OpenCL 1.2 error codes by name, and the ICD loader's "no platform".
#define TUV_CL_ERR(x) \
  { x, #x }
const std::pair<int, const char*> kClErrorNames[] = {TUV_CL_ERR(CL_SUCCESS),
                                                     TUV_CL_ERR(CL_DEVICE_NOT_FOUND),
                                                     TUV_CL_ERR(CL_DEVICE_NOT_AVAILABLE),
                                                     TUV_CL_ERR(CL_COMPILER_NOT_AVAILABLE),
                                                     TUV_CL_ERR(CL_MEM_OBJECT_ALLOCATION_FAILURE),
                                                     TUV_CL_ERR(CL_OUT_OF_RESOURCES),
                                                     TUV_CL_ERR(CL_OUT_OF_HOST_MEMORY),
                                                     TUV_CL_ERR(CL_PROFILING_INFO_NOT_AVAILABLE),
                                                     TUV_CL_ERR(CL_MEM_COPY_OVERLAP),
                                                     TUV_CL_ERR(CL_IMAGE_FORMAT_MISMATCH),
                                                     TUV_CL_ERR(CL_IMAGE_FORMAT_NOT_SUPPORTED),
                                                     TUV_CL_ERR(CL_BUILD_PROGRAM_FAILURE),
                                                     TUV_CL_ERR(CL_MAP_FAILURE),
                                                     TUV_CL_ERR(CL_MISALIGNED_SUB_BUFFER_OFFSET),
                                                     TUV_CL_ERR(CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST),
                                                     TUV_CL_ERR(CL_COMPILE_PROGRAM_FAILURE),
                                                     TUV_CL_ERR(CL_LINKER_NOT_AVAILABLE),
                                                     TUV_CL_ERR(CL_LINK_PROGRAM_FAILURE),
                                                     TUV_CL_ERR(CL_DEVICE_PARTITION_FAILED),
                                                     TUV_CL_ERR(CL_KERNEL_ARG_INFO_NOT_AVAILABLE),
                                                     TUV_CL_ERR(CL_INVALID_VALUE),
                                                     TUV_CL_ERR(CL_INVALID_DEVICE_TYPE),
                                                     TUV_CL_ERR(CL_INVALID_PLATFORM),
                                                     TUV_CL_ERR(CL_INVALID_DEVICE),
                                                     TUV_CL_ERR(CL_INVALID_CONTEXT),
                                                     TUV_CL_ERR(CL_INVALID_QUEUE_PROPERTIES),
                                                     TUV_CL_ERR(CL_INVALID_COMMAND_QUEUE),
                                                     TUV_CL_ERR(CL_INVALID_HOST_PTR),
                                                     TUV_CL_ERR(CL_INVALID_MEM_OBJECT),
                                                     TUV_CL_ERR(CL_INVALID_IMAGE_FORMAT_DESCRIPTOR),
                                                     TUV_CL_ERR(CL_INVALID_IMAGE_SIZE),
                                                     TUV_CL_ERR(CL_INVALID_SAMPLER),
                                                     TUV_CL_ERR(CL_INVALID_BINARY),
                                                     TUV_CL_ERR(CL_INVALID_BUILD_OPTIONS),
                                                     TUV_CL_ERR(CL_INVALID_PROGRAM),
                                                     TUV_CL_ERR(CL_INVALID_PROGRAM_EXECUTABLE),
                                                     TUV_CL_ERR(CL_INVALID_KERNEL_NAME),
                                                     TUV_CL_ERR(CL_INVALID_KERNEL_DEFINITION),
                                                     TUV_CL_ERR(CL_INVALID_KERNEL),
                                                     TUV_CL_ERR(CL_INVALID_ARG_INDEX),
                                                     TUV_CL_ERR(CL_INVALID_ARG_VALUE),
                                                     TUV_CL_ERR(CL_INVALID_ARG_SIZE),
                                                     TUV_CL_ERR(CL_INVALID_KERNEL_ARGS),
                                                     TUV_CL_ERR(CL_INVALID_WORK_DIMENSION),
                                                     TUV_CL_ERR(CL_INVALID_WORK_GROUP_SIZE),
                                                     TUV_CL_ERR(CL_INVALID_WORK_ITEM_SIZE),
                                                     TUV_CL_ERR(CL_INVALID_GLOBAL_OFFSET),
                                                     TUV_CL_ERR(CL_INVALID_EVENT_WAIT_LIST),
                                                     TUV_CL_ERR(CL_INVALID_EVENT),
                                                     TUV_CL_ERR(CL_INVALID_OPERATION),
                                                     TUV_CL_ERR(CL_INVALID_GL_OBJECT),
                                                     TUV_CL_ERR(CL_INVALID_BUFFER_SIZE),
                                                     TUV_CL_ERR(CL_INVALID_MIP_LEVEL),
                                                     TUV_CL_ERR(CL_INVALID_GLOBAL_WORK_SIZE),
                                                     TUV_CL_ERR(CL_INVALID_PROPERTY),
                                                     TUV_CL_ERR(CL_INVALID_IMAGE_DESCRIPTOR),
                                                     TUV_CL_ERR(CL_INVALID_COMPILER_OPTIONS),
                                                     TUV_CL_ERR(CL_INVALID_LINKER_OPTIONS),
                                                     TUV_CL_ERR(CL_INVALID_DEVICE_PARTITION_COUNT),
                                                     {-1001, "CL_PLATFORM_NOT_FOUND_KHR"}};
#undef TUV_CL_ERR
}  // namespace

const char* clErrorName(int code) {
  for (const auto& [value, name] : kClErrorNames)
    if (value == code) return name;
  return "CL_UNKNOWN_ERROR";
}

std::string describe(const std::exception& e) {
  if (const auto* cl = dynamic_cast<const cl::Error*>(&e)) {
    return std::string(cl->what()) + " failed: " + clErrorName(cl->err()) + " (" + std::to_string(cl->err()) + ")";
  }
  return e.what();
}

// ----------------------------------------------------------------------------- sources

namespace {
std::string rawKernelSource(const std::string& file) {
  if (const char* dir = std::getenv("TUV_KERNEL_DIR"); dir && *dir) return readFile(fs::path(dir) / file);
  for (const auto& k : embeddedKernelSources())
    if (file == k.file) return k.text;
  throw Error("no kernel source named " + file);
}
}  // namespace

std::string kernelSource(const std::string& file) {
  // A line `#include "other.cl"` is replaced by that kernel file (once per file), so kernel
  // families share helpers while the sources stay embedded, with no include path at run time.
  std::string out;
  std::vector<std::string> included{file};
  std::function<void(const std::string&)> expand = [&](const std::string& text) {
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
      const size_t a = line.find("#include \"");
      if (a != std::string::npos && line.find_first_not_of(" \t") == a) {
        const size_t b = line.find('"', a + 10);
        const std::string name = line.substr(a + 10, b - a - 10);
        if (std::find(included.begin(), included.end(), name) == included.end()) {
          included.push_back(name);
          expand(rawKernelSource(name));
        }
        continue;
      }
      out += line;
      out += '\n';
    }
  };
  expand(rawKernelSource(file));
  return out;
}

std::string buildOptions(std::initializer_list<KernelDefine> defines) {
  std::string options;
  for (const KernelDefine& d : defines)
    options += (options.empty() ? "-D" : " -D") + std::string(d.name) + "=" + std::to_string(d.value);
  return options;
}

// ----------------------------------------------------------------------------- selection

namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool isIndexList(const std::string& s) {
  return !s.empty() && s.find_first_not_of("0123456789,-") == std::string::npos &&
         std::isdigit(static_cast<unsigned char>(s[0]));
}

// "3" -> (3, 3), "1-3" -> (1, 3); UsageError naming the item of `spec` otherwise.
std::pair<int, int> indexRange(const std::string& item, const std::string& spec) {
  const size_t dash = item.find('-');
  int first = 0, last = 0;
  try {
    if (item.empty() || std::count(item.begin(), item.end(), '-') > 1) throw std::invalid_argument("");
    size_t used = 0;
    first = std::stoi(item.substr(0, dash), &used);
    if (used != (dash == std::string::npos ? item.size() : dash)) throw std::invalid_argument("");
    last = dash == std::string::npos ? first : std::stoi(item.substr(dash + 1), &used);
    if (dash != std::string::npos && used != item.size() - dash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw UsageError("bad device spec '" + spec + "': '" + item + "' is not an index or a range a-b");
  }
  if (last < first) throw UsageError("bad device spec '" + spec + "': empty range " + item);
  return {first, last};
}
}  // namespace

std::vector<int> selectDevices(const std::vector<DeviceInfo>& devices, const std::string& specIn) {
  const std::string spec = lower(specIn);
  std::vector<int> chosen;
  if (spec.empty()) throw UsageError("empty device spec (use all, cpu, gpu, indices or a name)");
  if (spec == "all" || spec == "cpu" || spec == "gpu") {
    for (const auto& d : devices)
      if (spec == "all" || d.type == spec) chosen.push_back(d.index);
  } else if (isIndexList(spec)) {
    std::stringstream ss(spec);
    std::string item;
    while (std::getline(ss, item, ',')) {
      const auto [first, last] = indexRange(item, specIn);
      for (int i = first; i <= last; ++i) {
        if (i >= static_cast<int>(devices.size()))
          throw UsageError("bad device spec '" + specIn + "': no device " + std::to_string(i) + " (" +
                           std::to_string(devices.size()) + " found; see `tuv devices`)");
        if (std::find(chosen.begin(), chosen.end(), i) == chosen.end()) chosen.push_back(i);
      }
    }
  } else {
    for (const auto& d : devices)
      if (lower(d.name).find(spec) != std::string::npos || lower(d.platform).find(spec) != std::string::npos)
        chosen.push_back(d.index);
  }
  if (chosen.empty())
    throw UsageError("device spec '" + specIn + "' selects no device (" + std::to_string(devices.size()) +
                     " found; see `tuv devices`)");
  return chosen;
}

std::string effectiveDeviceSpec(const std::string& flag) {
  if (!flag.empty()) return flag;
  if (const char* env = std::getenv("TUV_DEVICES"); env && *env) return env;
  return "all";
}

std::vector<DeviceInfo> selectedDevices(const std::string& flag) {
  const std::vector<DeviceInfo> all = listDevices();
  std::vector<DeviceInfo> chosen;
  for (int i : selectDevices(all, effectiveDeviceSpec(flag))) chosen.push_back(all[i]);
  return chosen;
}

// ----------------------------------------------------------------------------- discovery

namespace {
std::vector<std::pair<cl::Device, DeviceInfo>> discover() {
  std::vector<std::pair<cl::Device, DeviceInfo>> found;
  std::vector<cl::Platform> platforms;
  try {
    cl::Platform::get(&platforms);
  } catch (const cl::Error&) {
    return found;  // no ICD / no platform: an empty list, not an error
  }
  for (auto& platform : platforms) {
    std::vector<cl::Device> devices;
    try {
      platform.getDevices(CL_DEVICE_TYPE_ALL, &devices);
    } catch (const cl::Error&) {
      continue;  // a platform without devices
    }
    for (auto& d : devices) {
      DeviceInfo info;
      info.index = static_cast<int>(found.size());
      info.platform = platform.getInfo<CL_PLATFORM_NAME>();
      info.name = d.getInfo<CL_DEVICE_NAME>();
      const cl_device_type t = d.getInfo<CL_DEVICE_TYPE>();
      info.type = (t & CL_DEVICE_TYPE_GPU)           ? "gpu"
                  : (t & CL_DEVICE_TYPE_CPU)         ? "cpu"
                  : (t & CL_DEVICE_TYPE_ACCELERATOR) ? "accelerator"
                                                     : "other";
      info.driver = d.getInfo<CL_DRIVER_VERSION>();
      info.version = d.getInfo<CL_DEVICE_VERSION>();
      info.clcVersion = d.getInfo<CL_DEVICE_OPENCL_C_VERSION>();
      info.computeUnits = d.getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>();
      info.globalMemory = d.getInfo<CL_DEVICE_GLOBAL_MEM_SIZE>();
      info.maxAllocation = d.getInfo<CL_DEVICE_MAX_MEM_ALLOC_SIZE>();
      info.floatVector = d.getInfo<CL_DEVICE_NATIVE_VECTOR_WIDTH_FLOAT>();
      // Strings from some drivers carry a trailing NUL.
      for (std::string* s : {&info.platform, &info.name, &info.driver, &info.version, &info.clcVersion})
        while (!s->empty() && (s->back() == '\0' || s->back() == ' ')) s->pop_back();
      found.emplace_back(d, info);
    }
  }
  return found;
}
}  // namespace

std::vector<DeviceInfo> listDevices() {
  std::vector<DeviceInfo> out;
  for (auto& [d, info] : discover()) out.push_back(info);
  return out;
}

std::vector<std::shared_ptr<Device>> openDevices(const std::string& spec) {
  auto found = discover();
  if (found.empty())
    throw Error("no OpenCL device found (is an ICD such as pocl-opencl-icd installed? run `tuv devices`)");
  std::vector<DeviceInfo> infos;
  for (auto& f : found) infos.push_back(f.second);
  std::vector<std::shared_ptr<Device>> out;
  for (int i : selectDevices(infos, spec)) out.push_back(std::make_shared<Device>(found[i].first, found[i].second));
  return out;
}

Device::Device(cl::Device device, DeviceInfo info)
    : device_(device),
      info_(std::move(info)),
      context_(device_),
      queue_(context_, device_, CL_QUEUE_PROFILING_ENABLE) {}

// ----------------------------------------------------------------------------- program cache

namespace {
// The options a program is built with on `device`: `options`, and on PoCL a define naming the
// device. PoCL's CPU drivers keep one process-wide cache of loaded work-group functions (the
// "dlhandle cache", lib/CL/devices/common.c) keyed by the kernel's build hash: source, options
// and device type, not which device. Before PoCL 7.0 (commit c9ac4c0, "fix dlhandle cache") a
// finished launch gives back the first entry of its hash and local size, not necessarily the one
// it took, so two devices running one kernel at once with different global sizes (two frames'
// bounding boxes) give back each other's entries and abort ("pocl_release_dlhandle_cache:
// Assertion `found->ref_count > 0' failed"). With the define each device's programs hash apart.
// The kernels do not read it.
std::string deviceBuildOptions(const DeviceInfo& device, const std::string& options) {
  if (device.platform.find("Portable Computing Language") == std::string::npos) return options;
  return options + (options.empty() ? "" : " ") + "-DTUV_DEVICE_INDEX=" + std::to_string(device.index);
}
}  // namespace

namespace program_cache {

std::string directory() {
  if (const char* d = std::getenv("TUV_CACHE_DIR"); d && *d) return std::string(d) == "off" ? "" : d;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/tuv/kernels";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/tuv/kernels";
  return "";
}

std::string deviceIdentity(const DeviceInfo& d) {
  return d.platform + "\x1f" + d.name + "\x1f" + d.driver + "\x1f" + d.version;
}

std::string sideFile(const std::string& kind, const std::string& key) {
  const std::string dir = directory();
  return dir.empty() ? "" : dir + "/" + kind + "-" + hex64(fnv1a64(key)) + ".json";
}

namespace {
uint64_t cacheKey(const DeviceInfo& d, const std::string& source, const std::string& options) {
  return fnv1a64(deviceIdentity(d), fnv1a64("\x1f", 1, fnv1a64(options, fnv1a64("\x1f", 1, fnv1a64(source)))));
}

// Entry layout: magic, key, payload size, payload hash, payload. Anything else is corrupt.
constexpr char kMagic[8] = {'T', 'U', 'V', 'C', 'L', 'B', 'N', '1'};
struct Header {
  char magic[8];
  uint64_t key;
  uint64_t size;
  uint64_t hash;
};

bool load(const std::string& path, uint64_t key, std::vector<unsigned char>& binary) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  Header h{};
  if (!in.read(reinterpret_cast<char*>(&h), sizeof h)) return false;
  if (std::memcmp(h.magic, kMagic, 8) != 0 || h.key != key || h.size == 0 || h.size > (1ull << 30)) return false;
  binary.resize(h.size);
  if (!in.read(reinterpret_cast<char*>(binary.data()), static_cast<std::streamsize>(h.size))) return false;
  if (in.peek() != std::char_traits<char>::eof()) return false;
  return fnv1a64(binary.data(), binary.size()) == h.hash;
}

void store(const std::string& path, uint64_t key, const std::vector<unsigned char>& binary) {
  Header h{};
  std::memcpy(h.magic, kMagic, 8);
  h.key = key;
  h.size = binary.size();
  h.hash = fnv1a64(binary.data(), binary.size());
  std::string bytes(reinterpret_cast<const char*>(&h), sizeof h);
  bytes.append(reinterpret_cast<const char*>(binary.data()), binary.size());
  std::error_code ec;
  fs::create_directories(fs::path(path).parent_path(), ec);
  try {
    writeFileAtomic(path, bytes);
  } catch (const Error&) {
    // A read-only or full cache folder only costs a rebuild next time.
  }
}
}  // namespace

std::string entryPath(const DeviceInfo& device, const std::string& source, const std::string& options) {
  const std::string dir = directory();
  if (dir.empty()) return "";
  return dir + "/" + hex64(cacheKey(device, source, deviceBuildOptions(device, options))) + ".bin";
}

}  // namespace program_cache

namespace {
void buildOrThrow(cl::Program& program, cl::Device& device, const std::string& file, const std::string& options) {
  try {
    program.build({device}, options.c_str());
  } catch (const cl::Error& e) {
    std::string log;
    try {
      log = program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device);
    } catch (const cl::Error&) {
    }
    throw Error("building kernels/" + file + " failed: " + clErrorName(e.err()) + "\n" + log);
  }
}
}  // namespace

cl::Program Device::program(const std::string& file, const std::string& options) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string memoKey = file + '\n' + options;
  if (auto it = programs_.find(memoKey); it != programs_.end()) return it->second;

  const std::string source = kernelSource(file);
  const std::string path = program_cache::entryPath(info_, source, options);
  const uint64_t key = path.empty() ? 0 : std::stoull(fs::path(path).stem().string(), nullptr, 16);
  const std::string deviceOptions = deviceBuildOptions(info_, options);
  cl::Program program;
  bool built = false;
  std::vector<unsigned char> binary;
  if (!path.empty() && program_cache::load(path, key, binary)) {
    try {
      program = cl::Program(context_, {device_}, cl::Program::Binaries{binary});
      program.build({device_}, deviceOptions.c_str());
      built = true;
    } catch (const cl::Error&) {
      // A stale or corrupt entry is rebuilt from source below, never fatal.
    }
  }
  if (!built) {
    std::error_code ec;
    if (!path.empty()) fs::remove(path, ec);
    program = cl::Program(context_, source);
    buildOrThrow(program, device_, file, deviceOptions);
    if (!path.empty()) {
      auto binaries = program.getInfo<CL_PROGRAM_BINARIES>();
      if (!binaries.empty() && !binaries[0].empty()) program_cache::store(path, key, binaries[0]);
    }
  }
  programs_[memoKey] = program;
  return program;
}

cl::Kernel Device::kernel(const std::string& file, const std::string& name, const std::string& options) {
  cl::Program p = program(file, options);
  return cl::Kernel(p, name.c_str());
}

}  // namespace tuv
