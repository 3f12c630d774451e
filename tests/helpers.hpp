#pragma once
// Shared test helpers: temporary folders, random inputs, the real-data folder, running `tuv`.
#include <filesystem>
#include <map>
#include <random>
#include <string>

#include <opencv2/core.hpp>

#include "host/bench/kernel_inputs.hpp"
#include "host/core/uvmap.hpp"
#include "host/runtime/opencl.hpp"

namespace tuv::test {

namespace fs = std::filesystem;

// A fresh, empty folder under the build tree's test area, named after the test.
fs::path freshDir(const std::string& name);

// ../shared/data from the source tree, or $TUV_DATA; empty when absent (tests then skip).
fs::path dataDir();
// dataDir(), with a warning that the calling test is skipped when it is absent.
#define TUV_REQUIRE_DATA(var)                                 \
  const fs::path var = ::tuv::test::dataDir();                \
  if (var.empty()) {                                          \
    WARN("skipped: ../shared/data not found (set TUV_DATA)"); \
    return;                                                   \
  }

// Device `which` of all (tests run with POCL_DEVICES="pthread pthread"; tests/support).
Device& testDevice(int which = 0);
size_t testDeviceCount();

// Random UV maps and images (host/bench/kernel_inputs.hpp).
using bench::randomImage;
using bench::randomUvMap;

double maxAbsDiff(const cv::Mat& a, const cv::Mat& b);

// A quiet `tuv synth` sequence in out (frames x size x size, tile-texel tiles); returns out.
fs::path makeSynth(const fs::path& out, int frames, int size = 256, int tile = 200);

// Every file under dir (its path relative to dir -> its bytes): what a refused command must leave as it was.
std::map<std::string, std::string> allFiles(const fs::path& dir);

struct CommandResult {
  int exitCode;
  std::string output;  // stdout and stderr together
};
// Runs a shell command line, stdout and stderr together.
CommandResult runShell(const std::string& command);
// Runs build/tuv with `args` (a shell-quoted string), optional extra environment assignments.
CommandResult runTuv(const std::string& args, const std::string& env = "");

}  // namespace tuv::test
