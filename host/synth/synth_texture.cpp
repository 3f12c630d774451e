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

}  // namespace

cv::Mat synthTexture(const AtlasLayout& atlas, uint64_t seed) {
  cv::Mat t(atlas.size(), CV_32FC4);
  std::mt19937_64 rng(seed * 7919 + 17);
  std::uniform_real_distribution<double> unit(0, 1);
  const int n = atlas.tile;
  const double scale = n / 200.0;  // patterns keep their size in UV when the tile size changes
  for (int p = 1; p <= atlas.parts(); ++p) {
    const cv::Rect r = atlas.tileRect(p);
    const double hue = unit(rng), hue2 = unit(rng);
    const double stripeAngle = unit(rng) * kPi, stripeFreq = (6 + 10 * unit(rng)) / (200.0 * scale);
    const int pattern = p % 4;
    const bool skin = p == 3 || p == 4 || p == 5 || p == 6 || p == 23 || p == 24;
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const double u = x / double(n - 1), v = 1 - y / double(n - 1);
        const double grain = valueNoise(x, y, 3 * scale, seed + p);
        cv::Vec3d c;
        const bool hairBand = (p == 23 || p == 24) && v < 0.32;
        const bool garmentBand = ((p == 7 || p == 8 || p == 11 || p == 12) && u > 0.5) || (p == 2 && v < 0.4);
        if (hairBand) {
          // Strands running down the hair, dark brown.
          const double strand = 0.5 + 0.5 * std::sin(2 * kPi * u * 28 + 3 * valueNoise(x, y, 9 * scale, seed + 99));
          c = cv::Vec3d(0.10, 0.16, 0.28) * (0.6 + 0.4 * strand);
        } else if (garmentBand) {
          // A floral print: three colours from thresholded noise over a fine stripe.
          const double blob = valueNoise(x, y, 11 * scale, seed + 500 + (p == 2 ? 0 : 1));
          const double blob2 = valueNoise(x + 37, y + 11, 6 * scale, seed + 700);
          const double stripe = 0.85 + 0.15 * std::sin(2 * kPi * (x + y) / (7 * scale));
          c = (blob > 0.62   ? cv::Vec3d(0.25, 0.2, 0.85)
               : blob2 > 0.6 ? cv::Vec3d(0.9, 0.85, 0.3)
                             : cv::Vec3d(0.3, 0.55, 0.35)) *
              stripe;
        } else if (skin) {
          c = cv::Vec3d(0.55, 0.66, 0.86) * (0.88 + 0.12 * grain) +
              cv::Vec3d(0, 0, 0.05) * valueNoise(x, y, 17 * scale, seed + 3);
        } else {
          const cv::Vec3d a = hueColour(hue, 0.6, 0.85), b = hueColour(hue2, 0.7, 0.45);
          double m = 0;
          if (pattern == 0) m = ((x / int(10 * scale + 1)) + (y / int(10 * scale + 1))) % 2;
          if (pattern == 1)
            m = std::sin(2 * kPi * stripeFreq * (x * std::cos(stripeAngle) + y * std::sin(stripeAngle))) > 0;
          if (pattern == 2) {
            const double cx = std::fmod(x, 16 * scale) - 8 * scale, cy = std::fmod(y, 16 * scale) - 8 * scale;
            m = cx * cx + cy * cy < 16 * scale * scale;
          }
          if (pattern == 3) m = valueNoise(x, y, 8 * scale, seed + 40 + p) > 0.55;
          c = a * (1 - m) + b * m;
          c *= 0.85 + 0.15 * grain;
        }
        auto& texel = t.at<cv::Vec4f>(r.y + y, r.x + x);
        for (int ch = 0; ch < 3; ++ch)
          texel[ch] = static_cast<float>(std::round(std::clamp(c[ch], 0.0, 1.0) * 255) / 255);
        texel[3] = 1;
      }
  }
  return t;
}

}  // namespace tuv
