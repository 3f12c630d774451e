#include "host/synth/synth_texture.hpp"

#include <cmath>
#include <random>

#include "host/viz/colours.hpp"

namespace tuv {

namespace {
constexpr double kPi = 3.14159265358979323846;

// Smooth value noise in [0,1] with a lattice spacing of `cell` texels.
double valueNoise(double x, double y, double cell, uint64_t seed) {
  auto hash = [seed](int64_t ix, int64_t iy) {
    uint64_t h = seed * 0x9E3779B97F4A7C15ull ^ (static_cast<uint64_t>(ix) * 0xC2B2AE3D27D4EB4Full) ^
                 (static_cast<uint64_t>(iy) * 0x165667B19E3779F9ull);
    h ^= h >> 29;
    h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 32;
    return (h & 0xFFFFFF) / double(0xFFFFFF);
  };
  const double fx = x / cell, fy = y / cell;
  const int64_t ix = static_cast<int64_t>(std::floor(fx)), iy = static_cast<int64_t>(std::floor(fy));
  const double tx = fx - ix, ty = fy - iy;
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  const double a = hash(ix, iy), b = hash(ix + 1, iy), c = hash(ix, iy + 1), d = hash(ix + 1, iy + 1);
  return (a * (1 - sx) + b * sx) * (1 - sy) + (c * (1 - sx) + d * sx) * sy;
}

// One part's tile: its look and the values drawn for it.
struct TileLook {
  int part;
  uint64_t seed;
  double scale;  // tile / 200: patterns keep their size in UV when the tile size changes
  double hue, hue2, stripeAngle, stripeFreq;
};

// Strands running down the hair, dark brown.
cv::Vec3d hairColour(const TileLook& l, int x, int y, double u) {
  const double strand = 0.5 + 0.5 * std::sin(2 * kPi * u * 28 + 3 * valueNoise(x, y, 9 * l.scale, l.seed + 99));
  return cv::Vec3d(0.10, 0.16, 0.28) * (0.6 + 0.4 * strand);
}

// A floral print: three colours from thresholded noise over a fine stripe.
cv::Vec3d printColour(const TileLook& l, int x, int y) {
  const double blob = valueNoise(x, y, 11 * l.scale, l.seed + 500 + (l.part == 2 ? 0 : 1));
  const double blob2 = valueNoise(x + 37, y + 11, 6 * l.scale, l.seed + 700);
  const double stripe = 0.85 + 0.15 * std::sin(2 * kPi * (x + y) / (7 * l.scale));
  return (blob > 0.62   ? cv::Vec3d(0.25, 0.2, 0.85)
          : blob2 > 0.6 ? cv::Vec3d(0.9, 0.85, 0.3)
                        : cv::Vec3d(0.3, 0.55, 0.35)) *
         stripe;
}

// Two colours of the part's hue in one of four patterns (by part): checks, stripes, dots, blots.
cv::Vec3d patternColour(const TileLook& l, int x, int y, double grain) {
  const cv::Vec3d a = hueColour(l.hue, 0.6, 0.85), b = hueColour(l.hue2, 0.7, 0.45);
  const double scale = l.scale;
  double m = 0;
  switch (l.part % 4) {
    case 0:
      m = ((x / int(10 * scale + 1)) + (y / int(10 * scale + 1))) % 2;
      break;
    case 1:
      m = std::sin(2 * kPi * l.stripeFreq * (x * std::cos(l.stripeAngle) + y * std::sin(l.stripeAngle))) > 0;
      break;
    case 2: {
      const double cx = std::fmod(x, 16 * scale) - 8 * scale, cy = std::fmod(y, 16 * scale) - 8 * scale;
      m = cx * cx + cy * cy < 16 * scale * scale;
      break;
    }
    default:
      m = valueNoise(x, y, 8 * scale, l.seed + 40 + l.part) > 0.55;
  }
  cv::Vec3d c = a * (1 - m) + b * m;
  c *= 0.85 + 0.15 * grain;
  return c;
}

cv::Vec3d texelColour(const TileLook& l, int x, int y, int n) {
  const int p = l.part;
  const double u = x / double(n - 1), v = 1 - y / double(n - 1);
  const double grain = valueNoise(x, y, 3 * l.scale, l.seed + p);
  const bool skin = p == 3 || p == 4 || p == 5 || p == 6 || p == 23 || p == 24;
  if ((p == 23 || p == 24) && v < 0.32) return hairColour(l, x, y, u);
  if (((p == 7 || p == 8 || p == 11 || p == 12) && u > 0.5) || (p == 2 && v < 0.4)) return printColour(l, x, y);
  if (skin)
    return cv::Vec3d(0.55, 0.66, 0.86) * (0.88 + 0.12 * grain) +
           cv::Vec3d(0, 0, 0.05) * valueNoise(x, y, 17 * l.scale, l.seed + 3);
  return patternColour(l, x, y, grain);
}

}  // namespace

cv::Mat synthTexture(const AtlasLayout& atlas, uint64_t seed) {
  cv::Mat t(atlas.size(), CV_32FC4);
  std::mt19937_64 rng(seed * 7919 + 17);
  std::uniform_real_distribution<double> unit(0, 1);
  const int n = atlas.tile;
  const double scale = n / 200.0;
  for (int p = 1; p <= atlas.parts(); ++p) {
    const cv::Rect r = atlas.tileRect(p);
    TileLook look{p, seed, scale, 0, 0, 0, 0};
    look.hue = unit(rng);
    look.hue2 = unit(rng);
    look.stripeAngle = unit(rng) * kPi;
    look.stripeFreq = (6 + 10 * unit(rng)) / (200.0 * scale);
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const cv::Vec3d c = texelColour(look, x, y, n);
        auto& texel = t.at<cv::Vec4f>(r.y + y, r.x + x);
        for (int ch = 0; ch < 3; ++ch)
          texel[ch] = static_cast<float>(std::round(std::clamp(c[ch], 0.0, 1.0) * 255) / 255);
        texel[3] = 1;
      }
  }
  return t;
}

}  // namespace tuv
