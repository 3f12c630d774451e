#include "host/metrics/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "host/io/frames.hpp"
#include "host/texture/texture.hpp"

namespace tuv {

double foregroundPsnr(const cv::Mat& a8, const cv::Mat& b8, const cv::Mat& mask) {
  CV_Assert(a8.size() == b8.size() && mask.size() == a8.size() && a8.depth() == CV_8U && b8.depth() == CV_8U);
  const cv::Mat a = bgrOf(a8), b = bgrOf(b8);
  double sum = 0;
  size_t n = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      if (!mask.at<uint8_t>(y, x)) continue;
      const cv::Vec3b p = a.at<cv::Vec3b>(y, x), q = b.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) {
        const double d = static_cast<double>(p[c]) - q[c];
        sum += d * d;
      }
      n += 3;
    }
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  if (sum == 0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(255.0 * 255.0 / (sum / n));
}

double ssim(const cv::Mat& a8, const cv::Mat& b8) {
  CV_Assert(a8.size() == b8.size() && a8.depth() == CV_8U && b8.depth() == CV_8U);
  cv::Mat a, b;
  bgrOf(a8).convertTo(a, CV_64F);
  bgrOf(b8).convertTo(b, CV_64F);
  const double c1 = std::pow(0.01 * 255, 2), c2 = std::pow(0.03 * 255, 2);
  auto blur = [](const cv::Mat& m) {
    cv::Mat out;
    cv::GaussianBlur(m, out, cv::Size(11, 11), 1.5);
    return out;
  };
  // Plain loops over the B, G, R values rather than matrix expressions (a dozen passes and
  // temporaries): the same operations in the same order, the same bits.
  const size_t n = a.total() * 3;
  cv::Mat aa(a.size(), a.type()), bb(a.size(), a.type()), ab(a.size(), a.type());
  {
    const double *pa = a.ptr<double>(), *pb = b.ptr<double>();
    double *paa = aa.ptr<double>(), *pbb = bb.ptr<double>(), *pab = ab.ptr<double>();
    for (size_t i = 0; i < n; ++i) {
      paa[i] = pa[i] * pa[i];
      pbb[i] = pb[i] * pb[i];
      pab[i] = pa[i] * pb[i];
    }
  }
  const cv::Mat ma = blur(a), mb = blur(b), saa = blur(aa), sbb = blur(bb), sab = blur(ab);
  cv::Mat map(a.size(), a.type());
  const double *mua = ma.ptr<double>(), *mub = mb.ptr<double>();
  const double *eaa = saa.ptr<double>(), *ebb = sbb.ptr<double>(), *eab = sab.ptr<double>();
  double* m = map.ptr<double>();
  for (size_t i = 0; i < n; ++i) {
    const double va = eaa[i] - mua[i] * mua[i], vb = ebb[i] - mub[i] * mub[i], cov = eab[i] - mua[i] * mub[i];
    const double num = (2 * mua[i] * mub[i] + c1) * (2 * cov + c2);
    const double den = (mua[i] * mua[i] + mub[i] * mub[i] + c1) * (va + vb + c2);
    m[i] = num / den;  // den >= c1 c2 > 0
  }
  const cv::Scalar mean = cv::mean(map);
  return (mean[0] + mean[1] + mean[2]) / 3;
}

cv::Mat tofFlow(const cv::Mat& prev8, const cv::Mat& cur8) {
  auto grey = [](const cv::Mat& m) {
    cv::Mat g;
    cv::cvtColor(bgrOf(m), g, cv::COLOR_BGR2GRAY);
    return g;
  };
  cv::Mat flow;
  cv::calcOpticalFlowFarneback(grey(prev8), grey(cur8), flow, 0.5, 3, 15, 3, 5, 1.2, 0);
  return flow;
}

double flowDistance(const cv::Mat& flowA, const cv::Mat& flowB) {
  cv::Mat d = flowA - flowB;
  std::vector<cv::Mat> c;
  cv::split(d, c);
  cv::Mat mag;
  cv::magnitude(c[0], c[1], mag);
  return cv::mean(mag)[0];
}

double temporalFlowError(const cv::Mat& outPrev8, const cv::Mat& outCur8, const cv::Mat& refPrev8,
                         const cv::Mat& refCur8) {
  return flowDistance(tofFlow(outPrev8, outCur8), tofFlow(refPrev8, refCur8));
}

TexelPixelPositions texelPixelPositions(const UvMap& uv, const AtlasLayout& atlas) {
  thread_local cv::Mat coords;  // each pixel's own position, made once per frame size and thread
  if (coords.size() != uv.size()) {
    coords.create(uv.size(), CV_32FC4);
    for (int y = 0; y < coords.rows; ++y)
      for (int x = 0; x < coords.cols; ++x) coords.at<cv::Vec4f>(y, x) = {float(x), float(y), 0, 1};
  }
  TexelPixelPositions p;
  // On the host: a frame covers a small part of the atlas, and the kernel's splat would clear,
  // resolve and read back all of it (the same bits either way).
  p.positions = splatSparse(coords, uv, atlas);
  densifyTexture(p.positions, coords, uv, atlas);
  p.seen.create(p.positions.size(), CV_8UC1);
  for (int y = 0; y < p.seen.rows; ++y) {
    const cv::Vec4f* t = p.positions.ptr<cv::Vec4f>(y);
    uint8_t* s = p.seen.ptr<uint8_t>(y);
    for (int x = 0; x < p.seen.cols; ++x) s[x] = t[x][3] >= 1 ? 255 : 0;
  }
  // Only the tiles of the frame's parts have texels to fill from (the others would be read
  // through for nothing).
  std::vector<bool> has(atlas.parts() + 1, false);
  for (int y = 0; y < uv.height(); ++y)
    for (int x = 0; x < uv.width(); ++x) has[std::min<int>(uv.part.at<uint8_t>(y, x), atlas.parts())] = true;
  std::vector<int> present;
  for (int part = 1; part <= atlas.parts(); ++part)
    if (has[part]) present.push_back(part);
  fillHoles(p.positions, atlas, present);
  return p;
}

TDiff temporalDifference(const UvMap& uvPrev, const UvMap& uvCur, const cv::Mat& renderPrev8, const cv::Mat& renderCur8,
                         const AtlasLayout& atlas) {
  CV_Assert(uvPrev.size() == uvCur.size());
  return temporalDifference(texelPixelPositions(uvPrev, atlas), texelPixelPositions(uvCur, atlas), uvCur, renderPrev8,
                            renderCur8, atlas);
}

// Only the four texels around each pixel are differenced, not the whole atlas.
cv::Mat pixelMotion(const TexelPixelPositions& prev, const TexelPixelPositions& cur, const UvMap& uv,
                    const AtlasLayout& atlas) {
  checkParts(uv, atlas);
  for (const TexelPixelPositions* t : {&prev, &cur})
    CV_Assert(t->positions.type() == CV_32FC4 && t->positions.size() == atlas.size() && t->positions.isContinuous());
  const int tile = atlas.tile, width = atlas.width();
  const std::vector<int32_t> offsets = atlas.tileOffsetTable();
  const int dx = tile > 1 ? 1 : 0, dy = tile > 1 ? width : 0;
  const auto* c = reinterpret_cast<const cv::Vec4f*>(cur.positions.data);
  const auto* p = reinterpret_cast<const cv::Vec4f*>(prev.positions.data);
  auto motion = [&](int32_t t) { return cv::Vec2f(c[t][0] - p[t][0], c[t][1] - p[t][1]); };
  cv::Mat v(uv.size(), CV_32FC2, cv::Scalar::all(0));
  for (int y = 0; y < uv.height(); ++y) {
    const uint8_t* part = uv.part.ptr<uint8_t>(y);
    const cv::Vec2f* u = uv.uv.ptr<cv::Vec2f>(y);
    cv::Vec2f* out = v.ptr<cv::Vec2f>(y);
    for (int x = 0; x < uv.width(); ++x) {
      if (part[x] == 0) continue;
      const KernelFootprint f = kernelFootprint(u[x], tile);
      const int32_t t = offsets[part[x]] + f.y * width + f.x;
      const float w = f.w00 + f.w10 + f.w01 + f.w11;
      if (w <= 0.0f) continue;
      const cv::Vec2f m00 = motion(t), m10 = motion(t + dx), m01 = motion(t + dy), m11 = motion(t + dy + dx);
      for (int k = 0; k < 2; ++k) out[x][k] = (f.w00 * m00[k] + f.w10 * m10[k] + f.w01 * m01[k] + f.w11 * m11[k]) / w;
    }
  }
  return v;
}

TDiff temporalDifference(const TexelPixelPositions& texelsPrev, const TexelPixelPositions& texelsCur,
                         const UvMap& uvCur, const cv::Mat& renderPrev8, const cv::Mat& renderCur8,
                         const AtlasLayout& atlas) {
  CV_Assert(renderPrev8.size() == uvCur.size() && renderCur8.size() == uvCur.size());
  // Texels seen in both frames; the others' motion is unknown (a part coming into view).
  const cv::Mat seenBoth = texelsCur.seen & texelsPrev.seen;
  const cv::Mat v = pixelMotion(texelsPrev, texelsCur, uvCur, atlas);
  cv::Mat map(uvCur.size(), CV_32FC2);
  for (int y = 0; y < map.rows; ++y)
    for (int x = 0; x < map.cols; ++x) {
      const cv::Vec2f d = v.at<cv::Vec2f>(y, x);
      map.at<cv::Vec2f>(y, x) = {x - d[0], y - d[1]};
    }
  cv::Mat warped;
  cv::remap(bgrOf(renderPrev8), warped, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  const cv::Mat cur = bgrOf(renderCur8);
  TDiff r;
  double sum = 0;
  for (int y = 0; y < cur.rows; ++y)
    for (int x = 0; x < cur.cols; ++x) {
      const int part = uvCur.part.at<uint8_t>(y, x);
      if (part == 0) continue;
      const cv::Point2f t = atlas.texelOf(part, uvCur.uv.at<cv::Vec2f>(y, x));
      const cv::Rect tile = atlas.tileRect(part);
      const int tx = std::clamp(cvRound(t.x), tile.x, tile.x + tile.width - 1);
      const int ty = std::clamp(cvRound(t.y), tile.y, tile.y + tile.height - 1);
      if (!seenBoth.at<uint8_t>(ty, tx)) {
        ++r.unseen;
        continue;
      }
      const cv::Vec3b a = cur.at<cv::Vec3b>(y, x), b = warped.at<cv::Vec3b>(y, x);
      sum += std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]);
      ++r.pixels;
    }
  r.mean = r.pixels ? sum / r.pixels : 0;
  return r;
}

void DriftAccumulator::add(const UvMap& a, const UvMap& b, const cv::Mat& flow, const cv::Mat& occlusion) {
  CV_Assert(a.size() == b.size() && flow.size() == a.size() && occlusion.size() == a.size());
  CV_Assert(flow.type() == CV_32FC2 && occlusion.type() == CV_8UC1);
  const double span = options_.tile - 1;
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x) {
      const int part = a.part.at<uint8_t>(y, x);
      if (!part || occlusion.at<uint8_t>(y, x)) continue;
      const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
      const double qx = x + f[0], qy = y + f[1];
      const int x0 = static_cast<int>(std::floor(qx)), y0 = static_cast<int>(std::floor(qy));
      const double fx = qx - x0, fy = qy - y0;
      double w = 0, u = 0, v = 0;
      for (int dy = 0; dy <= 1; ++dy)
        for (int dx = 0; dx <= 1; ++dx) {
          const int xx = x0 + dx, yy = y0 + dy;
          if (xx < 0 || yy < 0 || xx >= b.width() || yy >= b.height() || b.part.at<uint8_t>(yy, xx) != part) continue;
          const double wk = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
          const cv::Vec2f t = b.uv.at<cv::Vec2f>(yy, xx);
          w += wk;
          u += wk * t[0];
          v += wk * t[1];
        }
      if (w <= 1e-9) {
        distances_.push_back(static_cast<float>(options_.partPenalty));
        ++partChanges_;
        continue;
      }
      const cv::Vec2f t = a.uv.at<cv::Vec2f>(y, x);
      distances_.push_back(static_cast<float>(std::hypot((u / w - t[0]) * span, (v / w - t[1]) * span)));
    }
}

void DriftAccumulator::add(const DriftAccumulator& later) {
  distances_.insert(distances_.end(), later.distances_.begin(), later.distances_.end());
  partChanges_ += later.partChanges_;
}

DriftStats DriftAccumulator::stats() const {
  DriftStats s;
  s.pixels = distances_.size();
  s.partChanges = partChanges_;
  if (distances_.empty()) return s;
  double sum = 0;
  for (float d : distances_) sum += d;
  s.mean = sum / distances_.size();
  std::vector<float> sorted = distances_;
  const size_t k = std::min(sorted.size() - 1, static_cast<size_t>(std::ceil(0.95 * sorted.size())) - 1);
  std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
  s.p95 = sorted[k];
  return s;
}

}  // namespace tuv
