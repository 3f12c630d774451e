// The bilinear splat of kernels/warp.cl on the host, bit for bit (see warp.hpp, splatSparse).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "host/warp/warp.hpp"

namespace tuv {

namespace {
constexpr float kFixedOne = 2147483648.0f;  // warp.cl's FIXED_ONE, 2^31 per unit

// warp.cl's addFixed: a sample rounded to 64-bit fixed point.
uint64_t fixedOf(float value) { return static_cast<uint64_t>(std::fmax(value, 0.0f) * kFixedOne + 0.5f); }

// warp.cl's fixedValue: the high word counts 2^32 / 2^31 = 2 units.
float valueOf(uint64_t q) {
  return static_cast<float>(static_cast<uint32_t>(q >> 32)) * 2.0f +
         static_cast<float>(static_cast<uint32_t>(q)) * (1.0f / kFixedOne);
}

// A tile's (B, G, R, weight) sums in fixed point, kept zero between uses (a thread's own): only
// the texels touched are read and cleared.
struct TileSums {
  std::vector<uint64_t> sums;
  std::vector<int32_t> touched;

  void add(int32_t t, const cv::Vec4f& c, float w) {
    uint64_t* s = &sums[static_cast<size_t>(t) * 4];
    if (s[0] == 0 && s[1] == 0 && s[2] == 0 && s[3] == 0) touched.push_back(t);
    s[0] += fixedOf(w * c[0]);
    s[1] += fixedOf(w * c[1]);
    s[2] += fixedOf(w * c[2]);
    s[3] += fixedOf(w);
  }
  // Zero again, in case an exception left sums behind.
  void clear() {
    for (const int32_t t : touched)
      std::fill(&sums[static_cast<size_t>(t) * 4], &sums[static_cast<size_t>(t) * 4] + 4, 0);
    touched.clear();
  }
  // warp.cl's splat_resolve for the touched texels of `out` (the tile, zero elsewhere).
  void resolveInto(cv::Mat out, int tile) {
    for (const int32_t t : touched) {
      uint64_t* s = &sums[static_cast<size_t>(t) * 4];
      const float w = valueOf(s[3]);
      if (w >= kMinSplatWeight)
        out.at<cv::Vec4f>(t / tile, t % tile) = {valueOf(s[0]) / w, valueOf(s[1]) / w, valueOf(s[2]) / w, 1.0f};
      std::fill(s, s + 4, 0);
    }
    touched.clear();
  }
};

// warp.cl's splat_accumulate (bilinear) for the pixels of one part, in tile coordinates.
void accumulatePart(const std::vector<int>& pixels, const UvMap& uv, const cv::Mat& image, int tile, TileSums& sums) {
  const auto* uvs = reinterpret_cast<const cv::Vec2f*>(uv.uv.data);
  const auto* colours = reinterpret_cast<const cv::Vec4f*>(image.data);
  const int dx = tile > 1 ? 1 : 0, dy = tile > 1 ? tile : 0;
  for (const int i : pixels) {
    const KernelFootprint f = kernelFootprint(uvs[i], tile);
    const int32_t t = f.y * tile + f.x;
    sums.add(t, colours[i], f.w00);
    sums.add(t + dx, colours[i], f.w10);
    sums.add(t + dy, colours[i], f.w01);
    sums.add(t + dy + dx, colours[i], f.w11);
  }
}
}  // namespace

cv::Mat splatSparse(const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas) {
  CV_Assert(image.type() == CV_32FC4 && image.size() == uv.size());
  CV_Assert(image.isContinuous() && uv.part.isContinuous() && uv.uv.isContinuous());
  checkParts(uv, atlas);
  // One part at a time into one tile's sums, which stay in cache: over the whole atlas, most of
  // the time went in cache misses. Integer sums do not depend on the order.
  std::vector<std::vector<int>> pixelsOf(atlas.parts() + 1);
  const uint8_t* part = uv.part.ptr<uint8_t>();
  for (int i = 0; i < uv.height() * uv.width(); ++i)
    if (part[i]) pixelsOf[part[i]].push_back(i);
  thread_local TileSums sums;
  sums.clear();
  sums.sums.resize(static_cast<size_t>(atlas.tile) * atlas.tile * 4, 0);
  cv::Mat texture(atlas.size(), CV_32FC4, cv::Scalar::all(0));
  for (int p = 1; p <= atlas.parts(); ++p) {
    if (pixelsOf[p].empty()) continue;
    accumulatePart(pixelsOf[p], uv, image, atlas.tile, sums);
    sums.resolveInto(texture(atlas.tileRect(p)), atlas.tile);
  }
  return texture;
}

}  // namespace tuv
