#pragma once
// Kernel sources: embedded at build time (cmake/embed_kernels.cmake); with TUV_KERNEL_DIR set,
// read from that folder instead, so kernels can be edited without rebuilding.
#include <string>
#include <vector>

namespace tuv {

struct KernelSource {
  const char* file;  // e.g. "warp.cl"
  const char* text;
};

const std::vector<KernelSource>& embeddedKernelSources();

// The source of kernels/<file>; throws tuv::Error when there is none.
std::string kernelSource(const std::string& file);

}  // namespace tuv
