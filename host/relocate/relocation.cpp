#include "host/relocate/relocation.hpp"

#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"
#include "host/texture/texture.hpp"

namespace tuv {

FlowMethod parseFlowMethod(const std::string& name) {
  if (name == "dis") return FlowMethod::Dis;
  if (name == "farneback") return FlowMethod::Farneback;
  throw UsageError("--flow must be dis or farneback, not '" + name + "'");
}

std::string flowMethodName(FlowMethod m) { return m == FlowMethod::Dis ? "dis" : "farneback"; }

Correspondence Correspondence::identity(cv::Size atlas, const cv::Mat& texture) {
  Correspondence c;
  c.q.create(atlas, CV_32FC2);
  c.source.create(atlas, CV_8UC1);
  for (int y = 0; y < atlas.height; ++y)
    for (int x = 0; x < atlas.width; ++x) {
      c.q.at<cv::Vec2f>(y, x) = {float(x), float(y)};
      c.source.at<uint8_t>(y, x) = texture.at<cv::Vec4f>(y, x)[3] >= 1 ? uint8_t(TexelSource::Flow) : 0;
    }
  return c;
}

cv::Mat sourcesPicture(const Correspondence& c) {
  static const cv::Vec3b colours[] = {{0, 0, 0}, {60, 180, 60}, {220, 120, 30}, {40, 220, 240}, {40, 40, 230}};
  cv::Mat out(c.source.size(), CV_8UC3);
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) out.at<cv::Vec3b>(y, x) = colours[std::min<int>(c.source.at<uint8_t>(y, x), 4)];
  return out;
}

void RelocateStats::count(const Correspondence& c) {
  texels = flow = matched = intoHole = unresolved = 0;
  for (auto it = c.source.begin<uint8_t>(); it != c.source.end<uint8_t>(); ++it) {
    switch (TexelSource(*it)) {
      case TexelSource::None:
        continue;
      case TexelSource::Flow:
        ++flow;
        break;
      case TexelSource::Matched:
        ++matched;
        break;
      case TexelSource::IntoHole:
        ++intoHole;
        break;
      case TexelSource::Unresolved:
        ++unresolved;
        break;
    }
    ++texels;
  }
}

std::vector<float> texelsPerPixel(const UvMap& uv, const AtlasLayout& atlas) {
  std::vector<std::vector<float>> lengths(atlas.parts() + 1);
  auto texel = [&](int y, int x) { return atlas.texelInTile(uv.uv.at<cv::Vec2f>(y, x)); };
  for (int y = 0; y + 1 < uv.height(); ++y)
    for (int x = 0; x + 1 < uv.width(); ++x) {
      const int p = uv.part.at<uint8_t>(y, x);
      if (p == 0 || p > atlas.parts()) continue;
      for (const cv::Point d : {cv::Point(1, 0), cv::Point(0, 1)})
        if (uv.part.at<uint8_t>(y + d.y, x + d.x) == p) {
          const cv::Point2f e = texel(y + d.y, x + d.x) - texel(y, x);
          lengths[p].push_back(std::hypot(e.x, e.y));
        }
    }
  std::vector<float> scale(atlas.parts() + 1, 1.0f);
  for (int p = 1; p <= atlas.parts(); ++p) {
    auto& l = lengths[p];
    if (l.empty()) continue;
    std::nth_element(l.begin(), l.begin() + l.size() / 2, l.end());
    scale[p] = std::max(1.0f, l[l.size() / 2]);
  }
  return scale;
}

cv::Mat computeFlow(const cv::Mat& a, const cv::Mat& b, FlowMethod method) {
  cv::Mat flow;
  if (method == FlowMethod::Farneback) {
    // The official code's parameters for texture-to-texture flow.
    cv::calcOpticalFlowFarneback(a, b, flow, 0.5, 3, 5, 3, 5, 1.1, 0);
  } else {
    auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
    dis->calc(a, b, flow);
  }
  return flow;
}

namespace {
bool measured(const cv::Mat& texture, int y, int x) { return texture.at<cv::Vec4f>(y, x)[3] >= 1; }

// The tile of `texture` with its holes filled (push-pull), as 8-bit grey for the flow.
cv::Mat filledGrey(const cv::Mat& texture, const cv::Rect& tile) {
  cv::Mat t = texture(tile).clone();
  fillHoles(t, AtlasLayout::singleChart(tile.width));
  cv::Mat bgr, grey;
  cv::cvtColor(t, bgr, cv::COLOR_BGRA2BGR);
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(grey, CV_8U, 255.0);
  return grey;
}

// The tile's colours blurred over about one pixel's footprint, holes left out (normalised
// convolution); alpha as it was.
cv::Mat blurredTile(const cv::Mat& texture, const cv::Rect& tile, float scale) {
  cv::Mat t = texture(tile).clone();
  if (scale <= 1) return t;
  std::vector<cv::Mat> ch;
  cv::split(t, ch);
  cv::Mat w = ch[3] >= 1;
  w.convertTo(w, CV_32F, 1.0 / 255.0);
  cv::Mat premult;
  cv::merge(std::vector<cv::Mat>{ch[0].mul(w), ch[1].mul(w), ch[2].mul(w), w}, premult);
  cv::GaussianBlur(premult, premult, cv::Size(0, 0), 0.5 * scale);
  std::vector<cv::Mat> b;
  cv::split(premult, b);
  const cv::Mat safe = cv::max(b[3], 1e-6f);
  cv::merge(std::vector<cv::Mat>{b[0] / safe, b[1] / safe, b[2] / safe, ch[3]}, t);
  return t;
}

// Bilinear colour of T_o at atlas position q over its measured texels inside `tile`; returns
// the weight of those texels (0: q sees only holes).
float sampleMeasured(const cv::Mat& texture, const cv::Rect& tile, cv::Point2f q, cv::Vec3f& colour) {
  const float fx = std::clamp(q.x, float(tile.x), float(tile.x + tile.width - 1));
  const float fy = std::clamp(q.y, float(tile.y), float(tile.y + tile.height - 1));
  const int x0 = std::min(static_cast<int>(fx), tile.x + tile.width - 2);
  const int y0 = std::min(static_cast<int>(fy), tile.y + tile.height - 2);
  const float ax = fx - x0, ay = fy - y0;
  float wsum = 0;
  cv::Vec3f sum(0, 0, 0);
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const float w = (dx ? ax : 1 - ax) * (dy ? ay : 1 - ay);
      const cv::Vec4f v = texture.at<cv::Vec4f>(y0 + dy, x0 + dx);
      if (v[3] < 1 || w <= 0) continue;
      sum += cv::Vec3f(v[0], v[1], v[2]) * w;
      wsum += w;
    }
  if (wsum > 0) colour = sum / wsum;
  return wsum;
}

// Q(u) = Q_n(Q'(u)) for the texels whose Q' (into T_n) lands where Q_n is known.
void chainThrough(const cv::Mat& qn, const cv::Rect& tile, Correspondence& c) {
  for (int y = tile.y; y < tile.y + tile.height; ++y)
    for (int x = tile.x; x < tile.x + tile.width; ++x) {
      uint8_t& source = c.source.at<uint8_t>(y, x);
      if (source != uint8_t(TexelSource::Flow)) {
        source = uint8_t(TexelSource::None);
        continue;
      }
      const cv::Vec2f q = c.q.at<cv::Vec2f>(y, x);
      cv::Vec3f to;
      if (sampleMeasured(qn, tile, {q[0], q[1]}, to) == 0) {
        source = uint8_t(TexelSource::None);
        continue;
      }
      c.q.at<cv::Vec2f>(y, x) = {to[0], to[1]};
    }
}

// Per texel: chained Flow, else direct Flow, else chained IntoHole, else direct.
void preferChained(const Correspondence& chained, const cv::Rect& tile, Correspondence& c) {
  auto rank = [](uint8_t s, bool isChained) {
    if (s == uint8_t(TexelSource::Flow)) return isChained ? 4 : 3;
    if (s == uint8_t(TexelSource::IntoHole)) return isChained ? 2 : 1;
    return 0;
  };
  for (int y = tile.y; y < tile.y + tile.height; ++y)
    for (int x = tile.x; x < tile.x + tile.width; ++x) {
      const uint8_t sc = chained.source.at<uint8_t>(y, x);
      if (rank(sc, true) > rank(c.source.at<uint8_t>(y, x), false)) {
        c.source.at<uint8_t>(y, x) = sc;
        c.q.at<cv::Vec2f>(y, x) = chained.q.at<cv::Vec2f>(y, x);
      }
    }
}

// Q's displacement Q(u) - u averaged over the texels of T_t around u (Gaussian, sigma in
// texels): per-texel choices between chained, direct, matched and predicted positions, and the
// flows' own noise, would otherwise tear the texture apart a little more at each link.
void smoothCorrespondence(const cv::Rect& tile, double sigma, Correspondence& c) {
  if (sigma <= 0) return;
  cv::Mat w(tile.size(), CV_32FC1, cv::Scalar(0)), dx(tile.size(), CV_32FC1, cv::Scalar(0)),
      dy(tile.size(), CV_32FC1, cv::Scalar(0));
  for (int y = 0; y < tile.height; ++y)
    for (int x = 0; x < tile.width; ++x) {
      if (c.source.at<uint8_t>(tile.y + y, tile.x + x) == uint8_t(TexelSource::None)) continue;
      const cv::Vec2f q = c.q.at<cv::Vec2f>(tile.y + y, tile.x + x);
      w.at<float>(y, x) = 1;
      dx.at<float>(y, x) = q[0] - (tile.x + x);
      dy.at<float>(y, x) = q[1] - (tile.y + y);
    }
  cv::GaussianBlur(w, w, cv::Size(0, 0), sigma);
  cv::GaussianBlur(dx, dx, cv::Size(0, 0), sigma);
  cv::GaussianBlur(dy, dy, cv::Size(0, 0), sigma);
  for (int y = 0; y < tile.height; ++y)
    for (int x = 0; x < tile.width; ++x) {
      if (c.source.at<uint8_t>(tile.y + y, tile.x + x) == uint8_t(TexelSource::None)) continue;
      const float n = std::max(w.at<float>(y, x), 1e-6f);
      c.q.at<cv::Vec2f>(tile.y + y, tile.x + x) = {
          std::clamp(tile.x + x + dx.at<float>(y, x) / n, float(tile.x), float(tile.x + tile.width - 1)),
          std::clamp(tile.y + y + dy.at<float>(y, x) / n, float(tile.y), float(tile.y + tile.height - 1))};
    }
}
}  // namespace

void flowTile(const cv::Mat& textureT, const cv::Mat& textureO, const cv::Rect& tile, const RelocateParams& params,
              float scale, Correspondence& c) {
  // Only the tile's used region (and a margin) goes through the flow.
  cv::Mat alphaT, alphaO;
  cv::extractChannel(textureT(tile), alphaT, 3);
  cv::extractChannel(textureO(tile), alphaO, 3);
  const cv::Rect usedT = cv::boundingRect(alphaT >= 1);
  if (usedT.empty()) return;
  const cv::Rect usedO = cv::boundingRect(alphaO >= 1);
  const cv::Rect used = usedO.empty() ? usedT : (usedT | usedO);
  const cv::Rect region = cv::Rect(used.x - params.margin, used.y - params.margin, used.width + 2 * params.margin,
                                   used.height + 2 * params.margin) &
                          cv::Rect(0, 0, tile.width, tile.height);
  cv::Mat greyT = filledGrey(textureT, tile)(region).clone();
  cv::Mat greyO = filledGrey(textureO, tile)(region).clone();
  // At the frame's resolution: finer, T_t and T_o differ in where the pixels sampled them.
  // ... but not so small that the flow has nothing to work with (hands, feet, a far head).
  const float factor = std::max(1.0f, std::min(scale, std::min(region.width, region.height) / 48.0f));
  const cv::Size small(cvRound(region.width / factor), cvRound(region.height / factor));
  cv::resize(greyT, greyT, small, 0, 0, cv::INTER_AREA);
  cv::resize(greyO, greyO, small, 0, 0, cv::INTER_AREA);
  cv::Mat flow = computeFlow(greyT, greyO, params.flow);
  if (params.flowSmoothing > 0) {
    // The true Q is smooth over a tile; fine patterns aliased differently in each frame make the
    // flow wander locally (moire), which a wide average over T_t's texels removes.
    cv::Mat w;
    cv::resize(alphaT(region) >= 1, w, small, 0, 0, cv::INTER_AREA);
    w.convertTo(w, CV_32F, 1.0 / 255.0);
    std::vector<cv::Mat> f;
    cv::split(flow, f);
    cv::Mat sw, s0, s1;
    const double sigma = params.flowSmoothing;
    cv::GaussianBlur(w, sw, cv::Size(0, 0), sigma);
    cv::GaussianBlur(f[0].mul(w), s0, cv::Size(0, 0), sigma);
    cv::GaussianBlur(f[1].mul(w), s1, cv::Size(0, 0), sigma);
    sw = cv::max(sw, 1e-6f);
    cv::merge(std::vector<cv::Mat>{s0 / sw, s1 / sw}, flow);
  }
  cv::resize(flow, flow, region.size(), 0, 0, cv::INTER_LINEAR);
  std::vector<cv::Mat> f2;
  cv::split(flow, f2);
  f2[0] *= double(region.width) / small.width;
  f2[1] *= double(region.height) / small.height;
  cv::merge(f2, flow);
  for (int y = 0; y < region.height; ++y)
    for (int x = 0; x < region.width; ++x) {
      const int ax = tile.x + region.x + x, ay = tile.y + region.y + y;
      if (!measured(textureT, ay, ax)) continue;
      const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
      c.q.at<cv::Vec2f>(ay, ax) = {ax + f[0], ay + f[1]};
      c.source.at<uint8_t>(ay, ax) = uint8_t(TexelSource::Flow);
    }
}

void checkColours(const cv::Mat& textureT, const cv::Mat& textureO, const cv::Rect& tile, double threshold, float scale,
                  Correspondence& c) {
  const float limit = static_cast<float>(threshold / 255.0);
  const cv::Mat blurT = blurredTile(textureT, tile, scale), blurO = blurredTile(textureO, tile, scale);
  const cv::Rect local(0, 0, tile.width, tile.height);
  for (int y = tile.y; y < tile.y + tile.height; ++y)
    for (int x = tile.x; x < tile.x + tile.width; ++x) {
      uint8_t& source = c.source.at<uint8_t>(y, x);
      if (source != uint8_t(TexelSource::Flow)) continue;
      const cv::Vec2f q = c.q.at<cv::Vec2f>(y, x);
      if (q[0] < tile.x - 0.5f || q[0] > tile.x + tile.width - 0.5f || q[1] < tile.y - 0.5f ||
          q[1] > tile.y + tile.height - 0.5f) {
        source = uint8_t(TexelSource::None);
        continue;
      }
      cv::Vec3f colour;
      if (sampleMeasured(blurO, local, {q[0] - tile.x, q[1] - tile.y}, colour) == 0) {
        source = uint8_t(TexelSource::IntoHole);
        continue;
      }
      const cv::Vec4f t = blurT.at<cv::Vec4f>(y - tile.y, x - tile.x);
      if (cv::norm(cv::Vec3f(t[0], t[1], t[2]) - colour) > limit) source = uint8_t(TexelSource::None);
    }
}

Correspondence relocate(const cv::Mat& textureT, const cv::Mat& textureO, const AtlasLayout& atlas,
                        const RelocateParams& params, const std::vector<float>& scales, RelocateStats* stats,
                        const ChainLink* via) {
  CV_Assert(textureT.type() == CV_32FC4 && textureO.type() == CV_32FC4 && textureT.size() == atlas.size() &&
            textureO.size() == atlas.size());
  Correspondence c;
  c.q = cv::Mat(atlas.size(), CV_32FC2, cv::Scalar(0, 0));
  c.source = cv::Mat(atlas.size(), CV_8UC1, cv::Scalar(0));
  std::vector<int> parts;  // the tiles T_t uses
  for (int p = 1; p <= atlas.parts(); ++p) {
    cv::Mat alpha;
    cv::extractChannel(textureT(atlas.tileRect(p)), alpha, 3);
    if (cv::countNonZero(alpha >= 1) > 0) parts.push_back(p);
  }
  // Each step over all tiles in parallel, so that each step's time can be told apart.
  auto overTiles = [&](auto fn) {
    cv::parallel_for_(cv::Range(0, static_cast<int>(parts.size())), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i)
        fn(parts[i], atlas.tileRect(parts[i]), parts[i] < int(scales.size()) ? scales[parts[i]] : 1.0f);
    });
  };
  auto start = Clock::now();
  Correspondence chained;
  if (via) chained = Correspondence{c.q.clone(), c.source.clone()};
  overTiles([&](int p, const cv::Rect& tile, float k) {
    flowTile(textureT, textureO, tile, params, k, c);
    if (via) {
      flowTile(textureT, via->texture, tile, params, k, chained);
      // The neighbour's own colours confirm the link to it (consecutive frames look alike more
      // than a frame and the reference do).
      checkColours(textureT, via->texture, tile, params.thresholdFor(p), k, chained);
      chainThrough(via->q, tile, chained);
    }
  });
  RelocateStats s;
  s.flowSeconds = secondsSince(start);
  start = Clock::now();
  overTiles([&](int p, const cv::Rect& tile, float k) {
    checkColours(textureT, textureO, tile, params.thresholdFor(p), k, c);
    if (!via) return;
    if (params.referenceCheck > 0)
      checkColours(textureT, textureO, tile, params.referenceCheck * params.thresholdFor(p), k, chained);
    preferChained(chained, tile, c);
  });
  s.checkSeconds = secondsSince(start);
  start = Clock::now();
  overTiles([&](int p, const cv::Rect& tile, float k) {
    matchPatches(textureT, textureO, tile, params.thresholdFor(p), params.match, k, 0x9E3779B97F4A7C15ull * p, c);
  });
  overTiles([&](int, const cv::Rect& tile, float k) { smoothCorrespondence(tile, params.smoothing * k, c); });
  s.matchSeconds = secondsSince(start);
  s.count(c);
  if (stats) *stats = s;
  return c;
}

UvMap composeUv(const UvMap& po, const Correspondence& c, const AtlasLayout& atlas) {
  UvMap out = po.clone();
  for (int y = 0; y < po.height(); ++y)
    for (int x = 0; x < po.width(); ++x) {
      const int part = po.part.at<uint8_t>(y, x);
      if (part == 0) continue;
      const cv::Rect tile = atlas.tileRect(part);
      const auto f = atlas.footprint(atlas.texelInTile(po.uv.at<cv::Vec2f>(y, x)));
      cv::Vec2f sum(0, 0);
      float wsum = 0;
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
          const float w = f.weight(dx, dy);
          const int qx = tile.x + f.x0 + dx, qy = tile.y + f.y0 + dy;
          if (w <= 0 || c.source.at<uint8_t>(qy, qx) == uint8_t(TexelSource::None)) continue;
          sum += c.q.at<cv::Vec2f>(qy, qx) * w;
          wsum += w;
        }
      if (wsum <= 0) continue;  // no texel around: keep P^o
      const cv::Vec2f q = sum / wsum;
      const cv::Vec2f t = atlas.uvOfTexel({q[0] - tile.x, q[1] - tile.y});
      out.uv.at<cv::Vec2f>(y, x) = {std::clamp(t[0], 0.0f, 1.0f), std::clamp(t[1], 0.0f, 1.0f)};
    }
  return out;
}

}  // namespace tuv
