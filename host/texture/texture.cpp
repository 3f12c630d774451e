#include "host/texture/texture.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/io/frames.hpp"
#include "host/io/image_file.hpp"

namespace tuv {

cv::Mat extractTexture(WarpKernels& warp, const FrameInput& frame, const TextureParams& params) {
  cv::Mat texture = warp.splat(frame.image, frame.uv, params.atlas, params.sampling);
  if (params.fillHoles) fillHoles(texture, params.atlas);
  return texture;
}

namespace {
// A pixel's texel position in atlas coordinates.
cv::Point2f texelOf(const UvMap& uv, int y, int x, const AtlasLayout& atlas) {
  return atlas.texelOf(uv.part.at<uint8_t>(y, x), uv.uv.at<cv::Vec2f>(y, x));
}

// The median length in texels of the edges between horizontally neighbouring pixels of a part.
float typicalEdge(const UvMap& uv, const AtlasLayout& atlas) {
  std::vector<float> lengths;
  for (int y = 0; y < uv.height(); y += 2)
    for (int x = 0; x + 1 < uv.width(); x += 2) {
      const uint8_t p = uv.part.at<uint8_t>(y, x);
      if (p == 0 || uv.part.at<uint8_t>(y, x + 1) != p) continue;
      const cv::Point2f d = texelOf(uv, y, x + 1, atlas) - texelOf(uv, y, x, atlas);
      lengths.push_back(std::hypot(d.x, d.y));
    }
  if (lengths.empty()) return 1;
  std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
  return lengths[lengths.size() / 2];
}
// The longest side of a triangle, in texels: a fold or a seam stretches one across the atlas.
float longestEdge(cv::Point2f a, cv::Point2f b, cv::Point2f c) {
  auto len = [](cv::Point2f d) { return std::hypot(d.x, d.y); };
  return std::max({len(b - a), len(c - b), len(a - c)});
}
}  // namespace

namespace {
// One tile's colour sums and counts, kept zero between uses (a thread's own): only the texels
// touched are read and cleared.
struct TileSums {
  cv::Mat sum, count;
  std::vector<cv::Point> touched;

  void add(cv::Point t, const cv::Vec4f& v) {
    sum.at<cv::Vec4f>(t) += v;
    if (count.at<float>(t)++ == 0) touched.push_back(t);
  }
  // Zero again, in case an exception left sums behind.
  void clear() {
    for (const cv::Point& t : touched) {
      sum.at<cv::Vec4f>(t) = cv::Vec4f::all(0);
      count.at<float>(t) = 0;
    }
    touched.clear();
  }
  // Each touched texel of `out` (the tile) becomes its mean, measured.
  void resolveInto(cv::Mat& out) {
    for (const cv::Point& t : touched) {
      cv::Vec4f v = sum.at<cv::Vec4f>(t) / count.at<float>(t);
      v[3] = 1;
      out.at<cv::Vec4f>(t) = v;
      sum.at<cv::Vec4f>(t) = cv::Vec4f::all(0);
      count.at<float>(t) = 0;
    }
    touched.clear();
  }
};

// Rasterises pixel triangles of one part into its tile `out` (top-left texel `origin` in the
// atlas): each hole inside a triangle gets the barycentric blend of its corners' colours.
struct PartRaster {
  const cv::Mat& image;
  const UvMap& uv;
  const AtlasLayout& atlas;
  float maxEdge;
  cv::Mat out;
  cv::Point origin;
  TileSums& sums;

  void operator()(cv::Point a, cv::Point b, cv::Point c) const {  // pixel positions (x, y)
    const uint8_t p = uv.part.at<uint8_t>(a);
    if (uv.part.at<uint8_t>(b) != p || uv.part.at<uint8_t>(c) != p) return;
    const cv::Point2f ta = texelOf(uv, a.y, a.x, atlas), tb = texelOf(uv, b.y, b.x, atlas),
                      tc = texelOf(uv, c.y, c.x, atlas);
    if (longestEdge(ta, tb, tc) > maxEdge) return;
    const float det = (tb.x - ta.x) * (tc.y - ta.y) - (tc.x - ta.x) * (tb.y - ta.y);
    if (std::abs(det) < 1e-6f) return;
    const int tile = atlas.tile;
    const int x0 = std::max(origin.x, static_cast<int>(std::ceil(std::min({ta.x, tb.x, tc.x}))));
    const int x1 = std::min(origin.x + tile - 1, static_cast<int>(std::floor(std::max({ta.x, tb.x, tc.x}))));
    const int y0 = std::max(origin.y, static_cast<int>(std::ceil(std::min({ta.y, tb.y, tc.y}))));
    const int y1 = std::min(origin.y + tile - 1, static_cast<int>(std::floor(std::max({ta.y, tb.y, tc.y}))));
    const cv::Vec4f va = image.at<cv::Vec4f>(a), vb = image.at<cv::Vec4f>(b), vc = image.at<cv::Vec4f>(c);
    for (int ty = y0; ty <= y1; ++ty)
      for (int tx = x0; tx <= x1; ++tx) {
        const cv::Point local(tx - origin.x, ty - origin.y);
        if (out.at<cv::Vec4f>(local)[3] > 0) continue;  // the splat measured it
        const float wb = ((tx - ta.x) * (tc.y - ta.y) - (tc.x - ta.x) * (ty - ta.y)) / det;
        const float wc = ((tb.x - ta.x) * (ty - ta.y) - (tx - ta.x) * (tb.y - ta.y)) / det;
        const float wa = 1 - wb - wc;
        const float eps = -1e-4f;
        if (wa < eps || wb < eps || wc < eps) continue;
        sums.add(local, va * wa + vb * wb + vc * wc);
      }
  }
};
}  // namespace

void densifyTexture(cv::Mat& texture, const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas) {
  CV_Assert(texture.type() == CV_32FC4 && image.type() == CV_32FC4 && image.size() == uv.size());
  const int tile = atlas.tile;
  checkParts(uv, atlas);
  thread_local TileSums sums;
  sums.clear();
  if (sums.sum.rows != tile || sums.sum.cols != tile) {
    sums.sum = cv::Mat(tile, tile, CV_32FC4, cv::Scalar::all(0));
    sums.count = cv::Mat(tile, tile, CV_32FC1, cv::Scalar(0));
  }
  // One part at a time, its triangles in row-major order as before (a texel only receives its
  // own part's, so the sums are the same), into one tile's sums, which stay in cache.
  std::vector<std::vector<cv::Point>> quadsOf(atlas.parts() + 1);  // top-left pixels, by its part
  for (int y = 0; y + 1 < uv.height(); ++y)
    for (int x = 0; x + 1 < uv.width(); ++x)
      if (const uint8_t p = uv.part.at<uint8_t>(y, x)) quadsOf[p].emplace_back(x, y);
  PartRaster raster{image, uv, atlas, std::max(4.0f, 4 * typicalEdge(uv, atlas)), {}, {}, sums};
  for (int p = 1; p <= atlas.parts(); ++p) {
    if (quadsOf[p].empty()) continue;
    const cv::Rect r = atlas.tileRect(p);
    raster.out = texture(r);
    raster.origin = r.tl();
    for (const cv::Point& q : quadsOf[p]) {
      raster(q, {q.x + 1, q.y}, {q.x + 1, q.y + 1});
      raster(q, {q.x + 1, q.y + 1}, {q.x, q.y + 1});
    }
    sums.resolveInto(raster.out);
  }
}

cv::Mat denseTexture(WarpKernels& warp, const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas) {
  cv::Mat texture = warp.splat(image, uv, atlas, Sampling::Bilinear);
  densifyTexture(texture, image, uv, atlas);
  return texture;
}

namespace {
// The weight OpenCV's convertTo gives a measured texel (255 scaled by 1/255), as the fill always had.
float measuredWeight() {
  cv::Mat w;
  cv::Mat(1, 1, CV_8UC1, cv::Scalar(255)).convertTo(w, CV_32F, 1.0 / 255.0);
  return w.at<float>(0, 0);
}

// A pyramid level's colour, normalised from its premultiplied sums (CV_32FC3).
cv::Mat normalised(const cv::Mat& premult) {
  cv::Mat colour(premult.size(), CV_32FC3);
  for (int y = 0; y < premult.rows; ++y) {
    const cv::Vec4f* p = premult.ptr<cv::Vec4f>(y);
    cv::Vec3f* c = colour.ptr<cv::Vec3f>(y);
    for (int x = 0; x < premult.cols; ++x) {
      const float safe = std::max(p[x][3], 1e-12f);
      c[x] = {p[x][0] / safe, p[x][1] / safe, p[x][2] / safe};
    }
  }
  return colour;
}

// The holes of `tile` (level 0 of the pyramid) blended with `up`, the pulled level above (none
// for a one-texel tile), as every other level is. A hole's premultiplied weight is 0, so its blend
// (p / max(0, 1e-12)) * 0 + up * 1 is t * 0 + up, bit for bit: no division per texel (most of an
// atlas is holes).
void fillFrom(cv::Mat& tile, const cv::Mat& up) {
  for (int y = 0; y < tile.rows; ++y) {
    float* t = tile.ptr<float>(y);
    const float* u = up.empty() ? nullptr : up.ptr<float>(y);
    for (int x = 0; x < tile.cols; ++x, t += 4) {
      if (t[3] >= 1.0f) continue;
      for (int c = 0; c < 3; ++c) t[c] = u ? t[c] * 0.0f + u[3 * x + c] : (t[c] * 0.0f) / 1e-12f;
      t[3] = kFilledAlpha;
    }
  }
}

// Push-pull inside one tile (a CV_32FC4 view into the atlas, written in place). Loops over the
// texels rather than OpenCV's per-channel expressions: the same arithmetic in the same order
// (the same bits), without a dozen temporaries per level.
void fillTile(cv::Mat tile) {
  static const float kMeasured = measuredWeight();
  cv::Mat premult(tile.size(), CV_32FC4);
  int measured = 0;
  for (int y = 0; y < tile.rows; ++y) {
    const float* t = tile.ptr<float>(y);
    float* p = premult.ptr<float>(y);
    for (int i = 0; i < 4 * tile.cols; i += 4) {
      const float w = t[i + 3] >= 1.0f ? kMeasured : 0.0f;
      measured += w > 0;
      for (int c = 0; c < 3; ++c) p[i + c] = t[i + c] * w;
      p[i + 3] = w;
    }
  }
  if (measured == 0) return;  // nothing to fill from
  // Push: premultiplied averages down to one texel.
  std::vector<cv::Mat> pyramid{premult};
  while (pyramid.back().cols > 1 || pyramid.back().rows > 1) {
    const cv::Mat& top = pyramid.back();
    cv::Mat down;
    cv::resize(top, down, cv::Size(std::max(1, (top.cols + 1) / 2), std::max(1, (top.rows + 1) / 2)), 0, 0,
               cv::INTER_AREA);
    pyramid.push_back(down);
  }
  // Pull: each level normalised, the coarser level showing through where its coverage is partial.
  // Level 0 is only needed at its holes (measured texels keep their colour): there alone.
  cv::Mat above = normalised(pyramid.back());
  for (int k = static_cast<int>(pyramid.size()) - 2; k >= 1; --k) {
    const cv::Mat& level = pyramid[k];
    cv::Mat here = normalised(level), up;
    cv::resize(above, up, here.size(), 0, 0, cv::INTER_LINEAR);
    for (int y = 0; y < here.rows; ++y) {
      const cv::Vec4f* p = level.ptr<cv::Vec4f>(y);
      const cv::Vec3f* u = up.ptr<cv::Vec3f>(y);
      cv::Vec3f* h = here.ptr<cv::Vec3f>(y);
      for (int x = 0; x < here.cols; ++x) {
        const float w = std::min(p[x][3], 1.0f), rest = 1.0f - w;
        for (int c = 0; c < 3; ++c) h[x][c] = h[x][c] * w + u[x][c] * rest;
      }
    }
    above = here;
  }
  cv::Mat up;
  if (pyramid.size() > 1) cv::resize(above, up, tile.size(), 0, 0, cv::INTER_LINEAR);
  fillFrom(tile, up);
}
}  // namespace

void fillHoles(cv::Mat& texture, const AtlasLayout& atlas, const std::vector<int>& parts) {
  // Tiles are independent: one per core at a time.
  cv::parallel_for_(cv::Range(0, static_cast<int>(parts.size())), [&](const cv::Range& r) {
    for (int k = r.start; k < r.end; ++k) fillTile(texture(atlas.tileRect(parts[k])));
  });
}

void fillHoles(cv::Mat& texture, const AtlasLayout& atlas) {
  std::vector<int> all(atlas.parts());
  for (int p = 1; p <= atlas.parts(); ++p) all[p - 1] = p;
  fillHoles(texture, atlas, all);
}

void writeTexture(const fs::path& path, const cv::Mat& texture) {
  writeImageAtomic(path, toBgra8(texture));  // alpha 1 -> 255, kFilledAlpha -> 128, hole -> 0
}

cv::Mat readTexture(const fs::path& path) {
  const cv::Mat img = readImage(path);
  if (img.depth() != CV_8U || (img.channels() != 3 && img.channels() != 4))
    throw InputError(path.string(), "a texture atlas must be an 8-bit BGR or BGRA image");
  return toFloat4(img);  // alpha / 255: a texel's weight when rendering, 0 = hole
}

double textureCoverage(const cv::Mat& texture) {
  cv::Mat alpha;
  cv::extractChannel(texture, alpha, 3);
  return static_cast<double>(cv::countNonZero(alpha >= 1.0f)) / static_cast<double>(alpha.total());
}

}  // namespace tuv
