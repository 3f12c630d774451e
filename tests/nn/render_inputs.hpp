#pragma once
// The render's random inputs (tests/nn/test_render.cpp, test_ops.cpp): coordinates away from the
// texel grid, parts with background, textures, and coverage with holes.
#include <array>
#include <random>
#include <vector>

#include "host/nn/render.hpp"

namespace tuv::test {

inline const std::array<double, 3> kBackground = {0.2, 0.4, 0.6};
inline const std::array<float, 3> kBackgroundF = {0.2f, 0.4f, 0.6f};

// A coordinate whose texel position lies inside a cell, at least 0.15 texel from its grid
// lines (finite differences across one, or across a clamp, measure nothing), or one outside
// [0, 1] (clamped: a constant). `flip` for V, whose row is (1 - V)(tile - 1).
inline double coordinate(std::mt19937& rng, int tile, bool flip) {
  std::uniform_real_distribution<double> u(0, 1);
  if (u(rng) < 0.1) return u(rng) < 0.5 ? -0.2 : 1.3;
  const int cell = std::uniform_int_distribution<int>(0, tile - 2)(rng);
  const double t = (cell + 0.15 + 0.7 * u(rng)) / (tile - 1);
  return flip ? 1 - t : t;
}

// Parts 0..P (a fifth background); textures in [0, 1]; coverage 1, 0.5 or 0 (a hole).
inline RenderInputs randomInputs(const AtlasLayout& atlas, int n, int h, int w, bool withCoverage, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  RenderInputs in{n, h, w, {}, {}, {}, {}};
  const size_t pixels = size_t(n) * h * w, texPlane = size_t(atlas.width()) * atlas.height();
  for (size_t i = 0; i < pixels; ++i)
    in.part.push_back(u(rng) < 0.2 ? 0 : std::uniform_int_distribution<int>(1, atlas.parts())(rng));
  in.uv.resize(2 * pixels);
  for (int b = 0; b < n; ++b)
    for (int q = 0; q < h * w; ++q) {
      in.uv[(2 * b) * h * w + q] = coordinate(rng, atlas.tile, false);
      in.uv[(2 * b + 1) * h * w + q] = coordinate(rng, atlas.tile, true);
    }
  for (size_t i = 0; i < kRenderChannels * texPlane; ++i) in.texture.push_back(u(rng));
  if (withCoverage)
    for (size_t i = 0; i < texPlane; ++i) {
      const double r = u(rng);
      in.coverage.push_back(r < 0.15 ? 0.0 : r < 0.3 ? 0.5 : 1.0);
    }
  return in;
}

}  // namespace tuv::test
