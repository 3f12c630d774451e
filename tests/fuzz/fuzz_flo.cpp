// libFuzzer harness: the Middlebury .flo reader (readFlow).
#include <cstdlib>
#include <cstring>

#include "host/io/flow_io.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const tuv::fs::path file = tuv::fuzz::writeInput(data, size, "frame.flo");
  return tuv::fuzz::readRefusingBadFiles([&] {
    const cv::Mat flow = tuv::readFlow(file);
    // An accepted file is exactly its header's width x height of (dx, dy).
    int32_t w = 0, h = 0;
    std::memcpy(&w, data + 4, 4);
    std::memcpy(&h, data + 8, 4);
    if (flow.type() != CV_32FC2 || flow.cols != w || flow.rows != h) std::abort();
  });
}
