// libFuzzer harness: the lossless IUV .npy reader (readIuvNpy).
#include <cmath>
#include <cstdlib>

#include "host/io/iuv_io.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const tuv::fs::path file = tuv::fuzz::writeInput(data, size, "frame.npy");
  return tuv::fuzz::readRefusingBadFiles([&] {
    const tuv::UvMap uv = tuv::readIuvNpy(file);
    // What the reader promises: parts 0..24 and finite UVs where there is a part.
    for (int y = 0; y < uv.height(); ++y)
      for (int x = 0; x < uv.width(); ++x) {
        const int part = uv.part.at<uint8_t>(y, x);
        const cv::Vec2f t = uv.uv.at<cv::Vec2f>(y, x);
        if (part > tuv::kMaxPart || (part != 0 && !(std::isfinite(t[0]) && std::isfinite(t[1])))) std::abort();
      }
  });
}
