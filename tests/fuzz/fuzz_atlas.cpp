// libFuzzer harness: the texture atlas reader (readTexture, then the layout its size implies, as
// the render and eval jobs read an atlas).
#include <cstdlib>

#include "host/core/uvmap.hpp"
#include "host/texture/texture.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const tuv::fs::path file = tuv::fuzz::writeInput(data, size, "texture.png");
  return tuv::fuzz::readRefusingBadFiles([&] {
    const cv::Mat atlas = tuv::readTexture(file);
    if (atlas.type() != CV_32FC4) std::abort();
    tuv::AtlasLayout::fromAtlasSize(atlas.size(), file.string());
  });
}
