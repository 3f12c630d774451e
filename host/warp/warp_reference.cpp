// Plain C++ versions of kernels/warp.cl, written for clarity: the tests compare against them.
#include <algorithm>
#include <cmath>
#include <vector>

#include "host/warp/warp.hpp"

namespace tuv {

namespace {
struct TexelPos {
  float x, y;
};

TexelPos texelPosition(cv::Vec2f uv, int tile) {
  const float span = static_cast<float>(tile - 1);
  return {std::fmin(std::fmax(uv[0], 0.0f), 1.0f) * span, (1.0f - std::fmin(std::fmax(uv[1], 0.0f), 1.0f)) * span};
}

cv::Point nearestTexel(TexelPos p, int tile, Sampling s) {
  int x = s == Sampling::Truncate ? static_cast<int>(p.x) : static_cast<int>(std::floor(p.x + 0.5f));
  int y = s == Sampling::Truncate ? static_cast<int>(p.y) : static_cast<int>(std::floor(p.y + 0.5f));
  return {std::clamp(x, 0, tile - 1), std::clamp(y, 0, tile - 1)};
}

// The four texels of a bilinear footprint, clamped inside the tile, with their weights.
struct Footprint {
  cv::Point texel[4];
  float weight[4];
};

Footprint bilinearFootprint(TexelPos p, int tile) {
  const int x0 = std::clamp(static_cast<int>(std::floor(p.x)), 0, std::max(tile - 2, 0));
  const int y0 = std::clamp(static_cast<int>(std::floor(p.y)), 0, std::max(tile - 2, 0));
  const int x1 = std::min(x0 + 1, tile - 1), y1 = std::min(y0 + 1, tile - 1);
  const float fx = p.x - x0, fy = p.y - y0;
  return {{{x0, y0}, {x1, y0}, {x0, y1}, {x1, y1}}, {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy}};
}
}  // namespace

cv::Mat gatherReference(const UvMap& uv, const cv::Mat& texture, const AtlasLayout& atlas, Sampling s,
                        const Background& bg) {
  CV_Assert(texture.type() == CV_32FC4 && texture.size() == atlas.size());
  cv::Mat out(uv.size(), CV_32FC4);
  for (int y = 0; y < uv.height(); ++y) {
    for (int x = 0; x < uv.width(); ++x) {
      const cv::Vec4f back =
          bg.image ? bg.image->at<cv::Vec4f>(y, x) : cv::Vec4f(bg.color[0], bg.color[1], bg.color[2], bg.color[3]);
      const int part = uv.part.at<uint8_t>(y, x);
      cv::Vec4f& o = out.at<cv::Vec4f>(y, x);
      if (part == 0) {
        o = back;
        continue;
      }
      const cv::Mat tile = texture(atlas.tileRect(part));
      const TexelPos p = texelPosition(uv.uv.at<cv::Vec2f>(y, x), atlas.tile);
      if (s != Sampling::Bilinear) {
        const cv::Vec4f c = tile.at<cv::Vec4f>(nearestTexel(p, atlas.tile, s));
        o = c[3] > 0 ? cv::Vec4f(c[0], c[1], c[2], 1) : back;
        continue;
      }
      const Footprint f = bilinearFootprint(p, atlas.tile);
      double sum[3] = {0, 0, 0}, w = 0;
      for (int k = 0; k < 4; ++k) {
        const cv::Vec4f c = tile.at<cv::Vec4f>(f.texel[k]);
        const double wk = static_cast<double>(f.weight[k]) * c[3];
        for (int ch = 0; ch < 3; ++ch) sum[ch] += wk * c[ch];
        w += wk;
      }
      o = w > 0 ? cv::Vec4f(sum[0] / w, sum[1] / w, sum[2] / w, 1) : back;
    }
  }
  return out;
}

cv::Mat splatReference(const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas, Sampling s) {
  CV_Assert(image.type() == CV_32FC4 && image.size() == uv.size());
  cv::Mat texture(atlas.size(), CV_32FC4, cv::Scalar::all(0));
  if (s == Sampling::Truncate) {
    // Row-major scan: a later pixel overwrites an earlier one on the same texel.
    for (int y = 0; y < uv.height(); ++y)
      for (int x = 0; x < uv.width(); ++x) {
        const int part = uv.part.at<uint8_t>(y, x);
        if (part == 0) continue;
        const cv::Point t = nearestTexel(texelPosition(uv.uv.at<cv::Vec2f>(y, x), atlas.tile), atlas.tile, s);
        const cv::Vec4f c = image.at<cv::Vec4f>(y, x);
        texture(atlas.tileRect(part)).at<cv::Vec4f>(t) = cv::Vec4f(c[0], c[1], c[2], 1);
      }
    return texture;
  }
  std::vector<cv::Vec4d> sums(atlas.size().area(), cv::Vec4d(0, 0, 0, 0));
  auto add = [&](int part, cv::Point t, const cv::Vec4f& c, float w) {
    const cv::Rect r = atlas.tileRect(part);
    cv::Vec4d& a = sums[static_cast<size_t>(r.y + t.y) * atlas.width() + r.x + t.x];
    for (int ch = 0; ch < 3; ++ch) a[ch] += static_cast<double>(w * c[ch]);
    a[3] += w;
  };
  for (int y = 0; y < uv.height(); ++y)
    for (int x = 0; x < uv.width(); ++x) {
      const int part = uv.part.at<uint8_t>(y, x);
      if (part == 0) continue;
      const TexelPos p = texelPosition(uv.uv.at<cv::Vec2f>(y, x), atlas.tile);
      const cv::Vec4f c = image.at<cv::Vec4f>(y, x);
      if (s == Sampling::Nearest) {
        add(part, nearestTexel(p, atlas.tile, s), c, 1.0f);
      } else {
        const Footprint f = bilinearFootprint(p, atlas.tile);
        for (int k = 0; k < 4; ++k) add(part, f.texel[k], c, f.weight[k]);
      }
    }
  for (int i = 0; i < atlas.size().area(); ++i) {
    const cv::Vec4d& a = sums[i];
    if (a[3] >= kMinSplatWeight)
      texture.at<cv::Vec4f>(i / atlas.width(), i % atlas.width()) = cv::Vec4f(a[0] / a[3], a[1] / a[3], a[2] / a[3], 1);
  }
  return texture;
}

}  // namespace tuv
