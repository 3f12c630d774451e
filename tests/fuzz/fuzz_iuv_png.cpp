// libFuzzer harness: the DensePose IUV PNG reader (readIuvPng).
#include <cstdlib>

#include "host/io/iuv_io.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const tuv::fs::path file = tuv::fuzz::writeInput(data, size, "frame_IUV.png");
  return tuv::fuzz::readRefusingBadFiles([&] {
    const tuv::UvMap uv = tuv::readIuvPng(file);
    // What the stages rely on from an accepted map: parts 0..24, UVs of the same size.
    double maxPart = 0;
    cv::minMaxLoc(uv.part, nullptr, &maxPart);
    if (maxPart > tuv::kMaxPart || uv.part.size() != uv.uv.size() || uv.uv.type() != CV_32FC2) std::abort();
  });
}
