#include "host/bench/kernel_inputs.hpp"

#include <cmath>

#include "host/synth/synth.hpp"

namespace tuv::bench {

UvMap randomUvMap(int width, int height, int parts, double fill, std::mt19937& rng, float step) {
  UvMap uv(width, height);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::uniform_int_distribution<int> part(1, parts);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      if (unit(rng) >= fill) continue;
      float u = unit(rng), v = unit(rng);
      if (step > 0) {
        u = std::round(u / step) * step;
        v = std::round(v / step) * step;
      }
      uv.part.at<uint8_t>(y, x) = static_cast<uint8_t>(part(rng));
      uv.uv.at<cv::Vec2f>(y, x) = cv::Vec2f(u, v);
    }
  return uv;
}

cv::Mat randomImage(cv::Size size, std::mt19937& rng) {
  cv::Mat m(size, CV_32FC4);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (auto it = m.begin<cv::Vec4f>(); it != m.end<cv::Vec4f>(); ++it)
    *it = cv::Vec4f(unit(rng), unit(rng), unit(rng), 1);
  return m;
}

UvMap blockUvMap(int width, int height) {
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

cv::Mat patternedAtlas(int tile) {
  SynthParams p;
  p.tile = tile;
  return SynthScene(p).texture();
}

}  // namespace tuv::bench
