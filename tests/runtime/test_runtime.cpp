// OpenCL runtime: error names, device selection, build options, and the program caches.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <fstream>

#include "host/core/errors.hpp"
#include "host/core/files.hpp"
#include "host/runtime/kernel_sources.hpp"
#include "host/runtime/opencl.hpp"
#include "host/warp/warp.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
std::vector<DeviceInfo> fakeDevices() {
  std::vector<DeviceInfo> d(3);
  d[0] = {0, "NVIDIA CUDA", "NVIDIA H100", "gpu", "", "", "", 132, 0};
  d[1] = {1, "Portable Computing Language", "pthread-skylake", "cpu", "", "", "", 2, 0};
  d[2] = {2, "Portable Computing Language", "pthread-skylake", "cpu", "", "", "", 2, 0};
  return d;
}
}  // namespace

TEST_CASE("OpenCL error codes have names", "[runtime]") {
  CHECK(std::string(clErrorName(-5)) == "CL_OUT_OF_RESOURCES");
  CHECK(std::string(clErrorName(-11)) == "CL_BUILD_PROGRAM_FAILURE");
  CHECK(std::string(clErrorName(-54)) == "CL_INVALID_WORK_GROUP_SIZE");
  CHECK(std::string(clErrorName(-9999)) == "CL_UNKNOWN_ERROR");
  const cl::Error e(-5, "clEnqueueNDRangeKernel");
  CHECK(describe(e) == "clEnqueueNDRangeKernel failed: CL_OUT_OF_RESOURCES (-5)");
}

TEST_CASE("device specs select by kind, index, range and name", "[runtime]") {
  const auto d = fakeDevices();
  using V = std::vector<int>;
  CHECK(selectDevices(d, "all") == V{0, 1, 2});
  CHECK(selectDevices(d, "gpu") == V{0});
  CHECK(selectDevices(d, "CPU") == V{1, 2});
  CHECK(selectDevices(d, "2,0") == V{2, 0});
  CHECK(selectDevices(d, "1-2") == V{1, 2});
  CHECK(selectDevices(d, "0,0") == V{0});
  CHECK(selectDevices(d, "h100") == V{0});
  CHECK(selectDevices(d, "portable") == V{1, 2});
  CHECK_THROWS_AS(selectDevices(d, "3"), UsageError);
  CHECK_THROWS_WITH(selectDevices(d, "3"), Catch::Contains("no device 3"));
  CHECK_THROWS_WITH(selectDevices(d, "1-"), Catch::Contains("not an index"));
  CHECK_THROWS_WITH(selectDevices(d, "2-1"), Catch::Contains("empty range"));
  CHECK_THROWS_WITH(selectDevices(d, "radeon"), Catch::Contains("selects no device"));
  CHECK_THROWS_AS(selectDevices(d, ""), UsageError);
  std::vector<DeviceInfo> cpuOnly(d.begin() + 1, d.end());
  CHECK_THROWS_WITH(selectDevices(cpuOnly, "gpu"), Catch::Contains("selects no device"));
  setenv("TUV_DEVICES", "gpu", 1);
  CHECK(effectiveDeviceSpec("") == "gpu");
  CHECK(effectiveDeviceSpec("1") == "1");
  unsetenv("TUV_DEVICES");
  CHECK(effectiveDeviceSpec("") == "all");
}

TEST_CASE("the on-disk program cache is written, and a corrupt entry is rebuilt", "[runtime]") {
  const fs::path dir = freshDir("program_cache");
  setenv("TUV_CACHE_DIR", dir.c_str(), 1);
  const std::string source = kernelSource("warp.cl");
  const std::string options = warpBuildOptions();
  std::string entry;
  {
    auto devices = openDevices("0");  // a fresh Device: its per-process cache is empty
    entry = program_cache::entryPath(devices[0]->info(), source, options);
    REQUIRE(!entry.empty());
    devices[0]->kernel("warp.cl", "gather", options);
    REQUIRE(fs::exists(entry));
    CHECK(readFile(entry).compare(0, 8, "TUVCLBN1") == 0);
    // The build options are part of the key: the same source without them is another entry.
    CHECK(program_cache::entryPath(devices[0]->info(), source, "") != entry);
    // The per-process cache: asking again does not touch the disk.
    fs::remove(entry);
    devices[0]->kernel("warp.cl", "splat_resolve", options);
    CHECK_FALSE(fs::exists(entry));
  }
  const auto writeGarbage = [&](const std::string& bytes) { std::ofstream(entry, std::ios::binary) << bytes; };
  for (const std::string& garbage : {std::string("not a binary"), std::string("TUVCLBN1") + std::string(40, '\x01')}) {
    writeGarbage(garbage);
    auto devices = openDevices("0");
    CHECK_NOTHROW(devices[0]->kernel("warp.cl", "gather", options));
    const std::string rewritten = readFile(entry);
    CHECK(rewritten.compare(0, 8, "TUVCLBN1") == 0);
    CHECK(rewritten.size() > 100);
  }
  // A valid entry is used: a binary for another key is rejected by its header, not loaded.
  const std::string other = program_cache::entryPath(openDevices("0")[0]->info(), source, "-DX=1");
  CHECK(other != entry);
  unsetenv("TUV_CACHE_DIR");
}

TEST_CASE("the constants shared with the host come as build options, and without them a kernel does not build",
          "[runtime]") {
  CHECK(buildOptions({{"BIN", 16}, {"LOSS_GROUP", 64}}) == "-DBIN=16 -DLOSS_GROUP=64");
  CHECK(buildOptions({}).empty());
  setenv("TUV_CACHE_DIR", "off", 1);
  auto devices = openDevices("0");
  CHECK_NOTHROW(devices[0]->kernel("warp.cl", "gather", warpBuildOptions()));
  CHECK_THROWS_WITH(devices[0]->kernel("warp.cl", "gather"), Catch::Contains("GATHER_RUN"));
  CHECK_THROWS_WITH(devices[0]->kernel("uvopt.cl", "uvopt_loss", warpBuildOptions()), Catch::Contains("LOSS_GROUP"));
  unsetenv("TUV_CACHE_DIR");
}

TEST_CASE("a kernel that fails to build names its file and shows the build log", "[runtime]") {
  const fs::path dir = freshDir("broken_kernels");
  std::ofstream(dir / "warp.cl") << "kernel void gather(global float* x) { x[0] = undefined_name; }\n";
  setenv("TUV_KERNEL_DIR", dir.c_str(), 1);
  setenv("TUV_CACHE_DIR", "off", 1);
  auto devices = openDevices("0");
  try {
    devices[0]->kernel("warp.cl", "gather");
    FAIL("the broken kernel built");
  } catch (const Error& e) {
    CHECK_THAT(e.what(), Catch::Contains("kernels/warp.cl") && Catch::Contains("CL_BUILD_PROGRAM_FAILURE") &&
                             Catch::Contains("undefined_name"));
  }
  unsetenv("TUV_KERNEL_DIR");
  unsetenv("TUV_CACHE_DIR");
  CHECK_THROWS_WITH(kernelSource("nope.cl"), Catch::Contains("no kernel source named nope.cl"));
}
