#pragma once
// Benchmark inputs shared by the kernel benchmarks: a frame-sized UV map in the DensePose atlas,
// the frame cut into 4 x 6 blocks with one part each and smooth UVs inside, every pixel
// foreground (the heaviest case), and the synthetic sequences' patterned atlas.
#include <cmath>

#include "host/core/uvmap.hpp"
#include "host/synth/synth.hpp"
#include "host/warp/warp.hpp"

namespace tuv::bench {

inline UvMap blockUvMap(int width, int height) {
  UvMap uv(width, height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const int bx = x * 4 / width, by = y * 6 / height;
      const float fx = (x - bx * width / 4.0f) / (width / 4.0f), fy = (y - by * height / 6.0f) / (height / 6.0f);
      uv.part.at<uint8_t>(y, x) = static_cast<uint8_t>(1 + by + 6 * bx);
      uv.uv.at<cv::Vec2f>(y, x) = cv::Vec2f(0.05f + 0.9f * (fx + 0.1f * std::sin(6 * fy)) / 1.1f, 0.95f - 0.9f * fy);
    }
  return uv;
}

inline cv::Mat patternedAtlas(int tile) {
  SynthParams p;
  p.tile = tile;
  return SynthScene(p).texture();
}

}  // namespace tuv::bench
