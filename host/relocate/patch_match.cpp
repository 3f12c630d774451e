// Step 3 of the relocation (host/relocate/relocation.hpp): PatchMatch (Barnes et al. 2009) of
// the rejected texels of one tile of T_t against the same tile of T_o. Texture is uniform over
// large areas of clothing, where colour alone cannot tell places apart, so the cost adds a
// pull towards the position the accepted neighbours predict (their displacements, push-pull
// interpolated over the tile).
#include <cmath>
#include <limits>

#include <opencv2/core.hpp>

#include "host/relocate/relocation.hpp"
#include "host/texture/texture.hpp"

namespace tuv {

namespace {
constexpr float kInfinite = std::numeric_limits<float>::infinity();

struct TileMatcher {
  const cv::Mat& t;  // T_t, CV_32FC4 atlas
  const cv::Mat& o;  // T_o
  cv::Rect tile;
  PatchMatchParams params;
  int stride;     // texels between patch samples: one pixel of the frame
  cv::Mat prior;  // CV_32FC2 tile-sized: predicted T_o position (atlas coordinates)

  bool measuredO(int x, int y) const { return tile.contains({x, y}) && o.at<cv::Vec4f>(y, x)[3] >= 1; }
  // Mean squared colour difference (0..255 units) over the patch texels measured in both,
  // plus the pull towards the prior. Infinite when T_o has less than half of T_t's patch texels.
  float cost(int ux, int uy, int qx, int qy) const {
    if (!measuredO(qx, qy)) return kInfinite;
    const int r = params.patchRadius;
    float sum = 0;
    int both = 0, inT = 0;
    for (int dy = -r * stride; dy <= r * stride; dy += stride)
      for (int dx = -r * stride; dx <= r * stride; dx += stride) {
        const int ax = ux + dx, ay = uy + dy;
        if (!tile.contains({ax, ay})) continue;
        const cv::Vec4f a = t.at<cv::Vec4f>(ay, ax);
        if (a[3] < 1) continue;
        ++inT;
        if (!measuredO(qx + dx, qy + dy)) continue;
        const cv::Vec4f b = o.at<cv::Vec4f>(qy + dy, qx + dx);
        const float d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2];
        sum += d0 * d0 + d1 * d1 + d2 * d2;
        ++both;
      }
    if (both == 0 || 2 * both < inT) return kInfinite;
    const cv::Vec2f p = prior.at<cv::Vec2f>(uy - tile.y, ux - tile.x);
    const float ex = qx - p[0], ey = qy - p[1];
    return sum / both * 255.0f * 255.0f +
           static_cast<float>(params.priorWeight) * (ex * ex + ey * ey) / (stride * stride);
  }
  float rmsColour(int ux, int uy, int qx, int qy) const {  // cost without the prior, as RMS 0..255
    PatchMatchParams plain = params;
    plain.priorWeight = 0;
    TileMatcher m{t, o, tile, plain, stride, prior};
    return std::sqrt(m.cost(ux, uy, qx, qy));
  }
};

// The predicted T_o position of every texel of the tile: the displacements of the texels whose
// correspondence is settled (flow confirmed, or into a hole), interpolated push-pull.
cv::Mat predictedPositions(const Correspondence& c, const cv::Rect& tile) {
  cv::Mat d(tile.size(), CV_32FC4, cv::Scalar::all(0));
  for (int y = 0; y < tile.height; ++y)
    for (int x = 0; x < tile.width; ++x) {
      const auto s = TexelSource(c.source.at<uint8_t>(tile.y + y, tile.x + x));
      if (s != TexelSource::Flow && s != TexelSource::IntoHole) continue;
      const cv::Vec2f q = c.q.at<cv::Vec2f>(tile.y + y, tile.x + x);
      d.at<cv::Vec4f>(y, x) = {q[0] - (tile.x + x), q[1] - (tile.y + y), 0, 1};
    }
  fillHoles(d, AtlasLayout::singleChart(tile.width));  // no settled texel: stays zero (identity)
  cv::Mat prior(tile.size(), CV_32FC2);
  for (int y = 0; y < tile.height; ++y)
    for (int x = 0; x < tile.width; ++x) {
      const cv::Vec4f v = d.at<cv::Vec4f>(y, x);
      prior.at<cv::Vec2f>(y, x) = {tile.x + x + v[0], tile.y + y + v[1]};
    }
  return prior;
}

// The T_t texels of the tile that have colour and no correspondence yet.
std::vector<cv::Point> withoutCorrespondence(const cv::Mat& textureT, const cv::Rect& tile, const Correspondence& c) {
  std::vector<cv::Point> todo;
  for (int y = tile.y; y < tile.y + tile.height; ++y)
    for (int x = tile.x; x < tile.x + tile.width; ++x)
      if (c.source.at<uint8_t>(y, x) == uint8_t(TexelSource::None) && textureT.at<cv::Vec4f>(y, x)[3] >= 1)
        todo.push_back({x, y});
  return todo;
}

// Each texel's match (`match`, per tile texel) kept where its colours agree within `threshold`;
// else the prediction, in the tile, unresolved.
void settle(const std::vector<cv::Point>& todo, const cv::Mat& match, const TileMatcher& m, double threshold,
            Correspondence& c) {
  const cv::Rect& tile = m.tile;
  for (const cv::Point& u : todo) {
    const cv::Vec2i q = match.at<cv::Vec2i>(u.y - tile.y, u.x - tile.x);
    uint8_t& source = c.source.at<uint8_t>(u.y, u.x);
    if (q[0] >= 0 && m.rmsColour(u.x, u.y, q[0], q[1]) <= threshold) {
      c.q.at<cv::Vec2f>(u.y, u.x) = {float(q[0]), float(q[1])};
      source = uint8_t(TexelSource::Matched);
    } else {
      const cv::Vec2f p = m.prior.at<cv::Vec2f>(u.y - tile.y, u.x - tile.x);
      c.q.at<cv::Vec2f>(u.y, u.x) = {std::clamp(p[0], float(tile.x), float(tile.x + tile.width - 1)),
                                     std::clamp(p[1], float(tile.y), float(tile.y + tile.height - 1))};
      source = uint8_t(TexelSource::Unresolved);
    }
  }
}
}  // namespace

void matchPatches(const cv::Mat& textureT, const cv::Mat& textureO, const cv::Rect& tile, double threshold,
                  const PatchMatchParams& params, float scale, uint64_t seed, Correspondence& c) {
  const std::vector<cv::Point> todo = withoutCorrespondence(textureT, tile, c);
  if (todo.empty()) return;
  TileMatcher m{textureT, textureO, tile, params, std::max(1, cvRound(scale)), predictedPositions(c, tile)};
  // Current match (integer T_o texel) and its cost, per texel to do.
  cv::Mat match(tile.size(), CV_32SC2, cv::Scalar(-1, -1));
  cv::Mat best(tile.size(), CV_32FC1, cv::Scalar(kInfinite));
  auto at = [&](cv::Mat & m2, cv::Point u) -> auto& { return m2.at<cv::Vec2i>(u.y - tile.y, u.x - tile.x); };
  auto clampToTile = [&](cv::Point q) {
    return cv::Point(std::clamp(q.x, tile.x, tile.x + tile.width - 1),
                     std::clamp(q.y, tile.y, tile.y + tile.height - 1));
  };
  auto tryMatch = [&](cv::Point u, cv::Point q) {
    q = clampToTile(q);
    const float k = m.cost(u.x, u.y, q.x, q.y);
    float& b = best.at<float>(u.y - tile.y, u.x - tile.x);
    if (k < b) b = k, at(match, u) = {q.x, q.y};
  };
  for (const cv::Point& u : todo) {
    const cv::Vec2f p = m.prior.at<cv::Vec2f>(u.y - tile.y, u.x - tile.x);
    tryMatch(u, {static_cast<int>(std::lround(p[0])), static_cast<int>(std::lround(p[1]))});
  }
  cv::RNG rng(seed);
  for (int iteration = 0; iteration < params.iterations; ++iteration) {
    const bool forward = iteration % 2 == 0;
    const int step = forward ? 1 : -1;
    for (size_t k = 0; k < todo.size(); ++k) {
      const cv::Point u = todo[forward ? k : todo.size() - 1 - k];
      // Propagation: the neighbours just visited (left/up going forward, right/down going back)
      // suggest their own match shifted by one texel; settled neighbours their correspondence.
      for (const cv::Point d : {cv::Point(-step, 0), cv::Point(0, -step)}) {
        const cv::Point n = u + d;
        if (!tile.contains(n)) continue;
        const auto s = TexelSource(c.source.at<uint8_t>(n.y, n.x));
        if (s == TexelSource::None) {
          const cv::Vec2i q = at(match, n);
          if (q[0] >= 0) tryMatch(u, cv::Point(q[0], q[1]) - d);
        } else {
          const cv::Vec2f q = c.q.at<cv::Vec2f>(n.y, n.x);
          tryMatch(u, cv::Point(static_cast<int>(std::lround(q[0])), static_cast<int>(std::lround(q[1]))) - d);
        }
      }
      // Random search in shrinking windows around the current match.
      const cv::Vec2i current = at(match, u);
      if (current[0] < 0) continue;
      for (int r = params.searchRadius; r >= 1; r /= 2)
        tryMatch(u, {current[0] + rng.uniform(-r, r + 1), current[1] + rng.uniform(-r, r + 1)});
    }
  }
  settle(todo, match, m, threshold, c);
}

}  // namespace tuv
