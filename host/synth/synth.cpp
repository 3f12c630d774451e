#include "host/synth/synth.hpp"

#include <cmath>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "host/core/atlas_params.hpp"
#include "host/core/errors.hpp"
#include "host/io/frames.hpp"
#include "host/synth/synth_texture.hpp"
#include "host/texture/texture.hpp"
#include "host/viz/colours.hpp"
#include "host/warp/warp.hpp"

namespace tuv {

void SynthParams::declare(ParamTable& t) {
  t.add("frames", frames, "frames to generate", Range::between(1, 100000));
  t.add("width", width, "frame width", Range::between(64, 8192));
  t.add("height", height, "frame height", Range::between(64, 8192));
  t.add("seed", seed, "random seed (texture and raw-IUV defects)");
  t.add("garment", garment, "skirt | dress | trousers | none", {"skirt", "dress", "trousers", "none"});
  t.add("motion", motion, "small | large", {"small", "large"});
  t.add("noise", noise, "scale of the raw IUV's defects, 0 (clean) to 4", Range::between(0, 4));
}

void SynthParams::validate() const {
  SynthParams copy = *this;
  ParamTable table;
  copy.declare(table);
  declareTile(table, copy.tile);
  table.validate();
}

namespace {

constexpr double kPi = 3.14159265358979323846;

// ------------------------------------------------------------------------ the scene model

// A rectangle of (U, V) inside a tile.
struct UvRect {
  float u0, u1, v0, v1;
};
constexpr UvRect kFull{0.1f, 0.9f, 0.1f, 0.9f};

// Where an element's points live in the atlas. Element coordinates: s runs along the element
// (ellipses: -1..1, strips: 0..1 from the attached end), r across it (-1..1, r > 0 towards +x
// when upright). A strip's first `split` of its length is `upper`; the rest, and a whole
// ellipse, is cut into an r < 0 half (`left`) and an r >= 0 half (`right`) unless both are the
// same part, when the whole width maps to `left`.
struct Chart {
  float split = 0;
  int upperPart = 0;
  UvRect upper{};
  int leftPart = 0;
  UvRect left{};
  int rightPart = 0;
  UvRect right{};
};

Chart single(int part, UvRect rect) { return {0, 0, {}, part, rect, part, rect}; }
Chart halves(int leftPart, int rightPart, UvRect rect) { return {0, 0, {}, leftPart, rect, rightPart, rect}; }

struct Element {
  enum class Kind { Ellipse, Strip } kind = Kind::Ellipse;
  bool body = true;   // DensePose sees it (raw IUV); garments and hair are not body
  bool limb = false;  // arms and legs: where the raw IUV folds back on itself
  Chart chart;
  // Ellipse: centre, axis angle, half length a (along), half width b, superellipse exponent.
  cv::Point2d centre;
  double angle = 0, a = 1, b = 1, exponent = 2;
  // Strip: attached end, length, angle there, extra angle at the far end (bend, grows as s^2),
  // half width at both ends, flare exponent.
  cv::Point2d origin;
  double length = 1, angle0 = 0, bend = 0, width0 = 1, width1 = 1, flare = 1;
};

cv::Point2d along(double angle) { return {std::sin(angle), std::cos(angle)}; }  // 0 = pointing down
cv::Point2d across(double angle) { return {std::cos(angle), -std::sin(angle)}; }

cv::Point2d forward(const Element& e, double s, double r) {
  if (e.kind == Element::Kind::Ellipse) return e.centre + e.a * s * along(e.angle) + e.b * r * across(e.angle);
  const double th = e.angle0 + e.bend * s * s;
  const double w = e.width0 + (e.width1 - e.width0) * std::pow(std::max(s, 0.0), e.flare);
  return e.origin + e.length * s * along(th) + r * w * across(th);
}

// Element coordinates of point p, if p lies on the element.
bool inverse(const Element& e, cv::Point2d p, double& s, double& r) {
  if (e.kind == Element::Kind::Ellipse) {
    const cv::Point2d d = p - e.centre;
    s = d.dot(along(e.angle)) / e.a;
    r = d.dot(across(e.angle)) / e.b;
    return std::pow(std::abs(s), e.exponent) + std::pow(std::abs(r), e.exponent) <= 1.0;
  }
  // Newton on forward(s, r) = p, from the projection onto the chord.
  const cv::Point2d end = forward(e, 1, 0), chord = end - e.origin;
  s = std::clamp((p - e.origin).dot(chord) / chord.dot(chord), 0.0, 1.0);
  r = (p - forward(e, s, 0)).dot(across(e.angle0 + e.bend * s * s)) / std::max(e.width0, 1e-9);
  for (int it = 0; it < 10; ++it) {
    const cv::Point2d f = forward(e, s, r) - p;
    if (f.dot(f) < 1e-8) break;
    const double h = 1e-5;
    const cv::Point2d js = (forward(e, s + h, r) - forward(e, s - h, r)) / (2 * h);
    const cv::Point2d jr = (forward(e, s, r + h) - forward(e, s, r - h)) / (2 * h);
    const double det = js.x * jr.y - js.y * jr.x;
    if (std::abs(det) < 1e-12) return false;
    s -= (f.x * jr.y - f.y * jr.x) / det;
    r -= (js.x * f.y - js.y * f.x) / det;
    s = std::clamp(s, -0.5, 1.5);
    r = std::clamp(r, -3.0, 3.0);
  }
  const cv::Point2d f = forward(e, s, r) - p;
  return f.dot(f) < 1e-4 && s >= 0 && s <= 1 && std::abs(r) <= 1;
}

// Part and (U, V) of element coordinates, through the element's chart.
void chartAt(const Element& e, double s, double r, int& part, cv::Vec2f& uv) {
  const Chart& c = e.chart;
  const double sn = e.kind == Element::Kind::Ellipse ? (s + 1) / 2 : s;  // 0..1 along
  auto place = [&](const UvRect& rect, double acrossN, double alongN) {
    uv = cv::Vec2f(static_cast<float>(rect.u0 + (rect.u1 - rect.u0) * acrossN),
                   static_cast<float>(rect.v1 - (rect.v1 - rect.v0) * alongN));
  };
  if (e.kind == Element::Kind::Strip && sn < c.split) {
    part = c.upperPart;
    place(c.upper, (r + 1) / 2, sn / c.split);
    return;
  }
  const double alongN = e.kind == Element::Kind::Strip && c.split > 0 ? (sn - c.split) / (1 - c.split) : sn;
  if (c.leftPart == c.rightPart) {
    part = c.leftPart;
    place(c.left, (r + 1) / 2, alongN);
  } else if (r < 0) {
    part = c.leftPart;
    place(c.left, r + 1, alongN);
  } else {
    part = c.rightPart;
    place(c.right, r, alongN);
  }
}

Element ellipse(cv::Point2d centre, double angle, double a, double b, Chart chart, double exponent = 2) {
  Element e;
  e.kind = Element::Kind::Ellipse;
  e.centre = centre;
  e.angle = angle;
  e.a = a;
  e.b = b;
  e.chart = chart;
  e.exponent = exponent;
  return e;
}

// A limb hanging from `pivot`; `end` receives its far end.
Element limb(cv::Point2d pivot, double angle, double halfLength, double halfWidth, Chart chart, cv::Point2d* end) {
  Element e = ellipse(pivot + halfLength * along(angle), angle, halfLength, halfWidth, chart);
  e.limb = true;
  if (end) *end = pivot + 1.9 * halfLength * along(angle);  // joints overlap a little
  return e;
}

Element strip(cv::Point2d origin, double angle0, double bend, double length, double w0, double w1, double flare,
              Chart chart) {
  Element e;
  e.kind = Element::Kind::Strip;
  e.body = false;
  e.origin = origin;
  e.angle0 = angle0;
  e.bend = bend;
  e.length = length;
  e.width0 = w0;
  e.width1 = w1;
  e.flare = flare;
  e.chart = chart;
  return e;
}

// The garment over the legs, after the torso (`out` holds the hair, the legs and the torso):
// at phase `ph` of the motion, amplitude `k`.
void addGarment(const SynthParams& p, cv::Point2d hip, double lean, double ph, double k, std::vector<Element>& out) {
  const double H = p.height;
  if (p.garment == "trousers") {
    // Flared trouser legs over the lower legs, mapped to the outer half of the lower-leg tiles.
    for (int side : {+1, -1}) {
      const Element& lower = out[side > 0 ? 2 : 5];
      const cv::Point2d knee = lower.centre - lower.a * along(lower.angle);
      out.push_back(strip(knee, lower.angle, 0.12 * k * std::sin(ph - 1.0 + side), 0.20 * H, 0.036 * H, 0.075 * H, 1.2,
                          single(side < 0 ? 11 : 12, {0.55f, 0.95f, 0.1f, 0.9f})));
    }
  }
  if (p.garment == "skirt" || p.garment == "dress") {
    // The skirt swings with a lag behind the hips: its top band continues the torso tile, its
    // lower halves the outer halves of the upper-leg tiles.
    const bool dress = p.garment == "dress";
    out.push_back(
        strip(hip - 0.035 * H * along(lean), lean + 0.10 * k * std::sin(ph - 0.8),
              std::clamp(0.22 * k * std::sin(ph - 1.6), -0.45, 0.45), (dress ? 0.34 : 0.25) * H, 0.083 * H,
              (dress ? 0.19 : 0.16) * H, 1.3,
              {0.3f, 2, {0.05f, 0.95f, 0.05f, 0.38f}, 7, {0.55f, 0.95f, 0.1f, 0.9f}, 8, {0.55f, 0.95f, 0.1f, 0.9f}}));
  }
}

// The figure at frame t, back to front. Lengths are in units of the frame height.
std::vector<Element> pose(const SynthParams& p, int t) {
  const double k = p.motion == "large" ? 2.0 : 1.0;
  const double ph = 2 * kPi * t / kSynthMotionPeriod;
  const double H = p.height;
  const cv::Point2d hip(p.width / 2.0 + 0.015 * k * H * std::sin(ph), 0.55 * H);
  const double lean = 0.04 * k * std::sin(ph + 0.5);
  const cv::Point2d neck = hip - 0.30 * H * along(lean);
  const cv::Point2d headCentre = neck - 0.075 * H * along(1.5 * lean);
  std::vector<Element> out;

  // Hair: a strip hanging from the crown behind the head, swinging with a lag.
  Element hair = strip(headCentre - 0.072 * H * along(1.5 * lean), 1.5 * lean + 0.12 * k * std::sin(ph - 0.9),
                       0.10 * k * std::sin(ph - 1.6), 0.21 * H, 0.05 * H, 0.078 * H, 1.0,
                       {0, 0, {}, 23, {0.1f, 0.9f, 0.05f, 0.3f}, 24, {0.1f, 0.9f, 0.05f, 0.3f}});
  out.push_back(hair);

  // Legs (image right first: it is behind). DensePose right = the person's right = image left.
  for (int side : {+1, -1}) {
    const double swing = side * 0.22 * k * std::sin(ph);
    const cv::Point2d pivot = hip + side * 0.045 * H * across(lean);
    const double upperAngle = lean + swing + side * 0.03;
    const double lowerAngle = upperAngle - side * 0.12 * k * (1 - std::cos(ph + (side > 0 ? 0 : kPi))) / 2;
    const UvRect legBand{0.1f, 0.45f, 0.1f, 0.9f};  // the outer half of the leg tiles is the garment's
    cv::Point2d knee, ankle;
    out.push_back(limb(pivot, upperAngle, 0.10 * H, 0.042 * H, single(side < 0 ? 7 : 8, legBand), &knee));
    out.push_back(limb(knee, lowerAngle, 0.10 * H, 0.032 * H, single(side < 0 ? 11 : 12, legBand), &ankle));
    out.push_back(limb(ankle, lowerAngle + side * 1.2, 0.028 * H, 0.018 * H, single(side < 0 ? 6 : 5, kFull), nullptr));
  }
  // Torso: a rounded box.
  out.push_back(ellipse((hip + neck) / 2, lean, 0.15 * H, 0.085 * H, single(2, {0.1f, 0.9f, 0.42f, 0.95f}), 4));
  addGarment(p, hip, lean, ph, k, out);
  // Arms, swinging against the legs.
  for (int side : {+1, -1}) {
    const cv::Point2d shoulder = neck + 0.025 * H * along(lean) + side * 0.105 * H * across(lean);
    const double upperAngle = lean + side * (0.2 + 0.12 * k * std::sin(ph + kPi));
    cv::Point2d elbow, wrist;
    out.push_back(limb(shoulder, upperAngle, 0.065 * H, 0.027 * H, single(side < 0 ? 16 : 15, kFull), &elbow));
    out.push_back(
        limb(elbow, upperAngle + side * 0.15, 0.06 * H, 0.022 * H, single(side < 0 ? 20 : 19, kFull), &wrist));
    out.push_back(limb(wrist, upperAngle + side * 0.2, 0.025 * H, 0.02 * H, single(side < 0 ? 3 : 4, kFull), nullptr));
  }
  out.push_back(ellipse(headCentre, 1.5 * lean, 0.07 * H, 0.056 * H, halves(23, 24, {0.1f, 0.9f, 0.35f, 0.95f})));
  return out;
}

cv::Rect boundingBox(const Element& e, cv::Size size) {
  std::vector<cv::Point2f> pts;
  for (int i = 0; i <= 20; ++i) {
    const double s = e.kind == Element::Kind::Ellipse ? -1 + i / 10.0 : i / 20.0;
    for (double r : {-1.0, 0.0, 1.0}) pts.emplace_back(forward(e, s, r));
  }
  cv::Rect box = cv::boundingRect(pts);
  box.x -= 2;
  box.y -= 2;
  box.width += 4;
  box.height += 4;
  return box & cv::Rect(0, 0, size.width, size.height);
}

// ------------------------------------------------------------------------ rasterising

struct Raster {
  cv::Mat element, local, bodyElement, bodyLocal;
};

Raster rasterize(const std::vector<Element>& elements, cv::Size size) {
  Raster r{cv::Mat(size, CV_8UC1, cv::Scalar(0)), cv::Mat(size, CV_32FC2, cv::Scalar(0, 0)),
           cv::Mat(size, CV_8UC1, cv::Scalar(0)), cv::Mat(size, CV_32FC2, cv::Scalar(0, 0))};
  for (size_t i = 0; i < elements.size(); ++i) {
    const Element& e = elements[i];
    const cv::Rect box = boundingBox(e, size);
    for (int y = box.y; y < box.y + box.height; ++y)
      for (int x = box.x; x < box.x + box.width; ++x) {
        double s, rr;
        if (!inverse(e, {x + 0.5, y + 0.5}, s, rr)) continue;
        const cv::Vec2f sr(static_cast<float>(s), static_cast<float>(rr));
        r.element.at<uint8_t>(y, x) = static_cast<uint8_t>(i + 1);
        r.local.at<cv::Vec2f>(y, x) = sr;
        if (e.body) {
          r.bodyElement.at<uint8_t>(y, x) = static_cast<uint8_t>(i + 1);
          r.bodyLocal.at<cv::Vec2f>(y, x) = sr;
        }
      }
  }
  return r;
}

UvMap chartMap(const std::vector<Element>& elements, const cv::Mat& element, const cv::Mat& local) {
  UvMap uv(element.cols, element.rows);
  for (int y = 0; y < element.rows; ++y)
    for (int x = 0; x < element.cols; ++x) {
      const int id = element.at<uint8_t>(y, x);
      if (!id) continue;
      const cv::Vec2f sr = local.at<cv::Vec2f>(y, x);
      int part;
      cv::Vec2f t;
      chartAt(elements[id - 1], sr[0], sr[1], part, t);
      uv.part.at<uint8_t>(y, x) = static_cast<uint8_t>(part);
      uv.uv.at<cv::Vec2f>(y, x) = t;
    }
  return uv;
}

using Rng = std::mt19937_64;
using Unit = std::uniform_real_distribution<double>;

// The body's UVs with a per-frame, per-part offset and wobble that no motion explains, and folds
// (near one edge of a limb the estimate runs back over UVs it already used).
UvMap bodyUvs(const SynthParams& p, const std::vector<Element>& elements, const Raster& r, Rng& rng, Unit& unit) {
  std::normal_distribution<double> gauss(0, 1);
  const double q = p.noise;
  std::vector<cv::Vec4d> jitter(kMaxPart + 1);
  for (auto& j : jitter) j = cv::Vec4d(0.010 * q * gauss(rng), 0.010 * q * gauss(rng), 0.006 * q, 2 * kPi * unit(rng));
  UvMap uv(r.element.cols, r.element.rows);
  for (int y = 0; y < uv.height(); ++y)
    for (int x = 0; x < uv.width(); ++x) {
      const int id = r.bodyElement.at<uint8_t>(y, x);
      if (!id) continue;
      const Element& e = elements[id - 1];
      cv::Vec2f sr = r.bodyLocal.at<cv::Vec2f>(y, x);
      if (e.limb && q > 0 && sr[1] > 0.6f) sr[1] = 1.2f - sr[1];
      int part;
      cv::Vec2f t2;
      chartAt(e, sr[0], sr[1], part, t2);
      const cv::Vec4d& j = jitter[part];
      const double wob = j[2] * std::sin(3 * sr[0] + 2 * sr[1] + j[3]);
      t2[0] = static_cast<float>(std::clamp(t2[0] + j[0] + wob, 0.0, 1.0));
      t2[1] = static_cast<float>(std::clamp(t2[1] + j[1] - wob, 0.0, 1.0));
      uv.part.at<uint8_t>(y, x) = static_cast<uint8_t>(part);
      uv.uv.at<cv::Vec2f>(y, x) = t2;
    }
  return uv;
}

// Part-boundary errors: near an edge between two parts, labels bleed across.
void bleedLabels(UvMap& uv, double q, Rng& rng, Unit& unit) {
  const UvMap clean = uv.clone();
  const double bleed = std::min(1.0, 0.4 * q);
  for (int y = 1; y + 1 < uv.height(); ++y)
    for (int x = 1; x + 1 < uv.width(); ++x) {
      const int own = clean.part.at<uint8_t>(y, x);
      if (!own) continue;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int other = clean.part.at<uint8_t>(y + dy, x + dx);
          if (other && other != own && unit(rng) < bleed / 4) uv.part.at<uint8_t>(y, x) = static_cast<uint8_t>(other);
        }
    }
}

// Small holes, about one per 3000 foreground pixels at noise 1.
void punchHoles(UvMap& uv, double q, const cv::Mat& fg, Rng& rng) {
  const int holes = static_cast<int>(std::round(q * cv::countNonZero(fg) / 3000.0));
  std::vector<cv::Point> bodyPixels;
  cv::findNonZero(uv.part, bodyPixels);
  for (int h = 0; h < holes && !bodyPixels.empty(); ++h) {
    const cv::Point c = bodyPixels[rng() % bodyPixels.size()];
    const int radius = 1 + static_cast<int>(rng() % 3);
    cv::circle(uv.part, c, radius, cv::Scalar(0), cv::FILLED);
  }
}

// Spill: along about half of the outline, the estimate runs up to 2 px past the silhouette.
void spillPastOutline(UvMap& uv, const cv::Mat& fg, Rng& rng, Unit& unit) {
  const double f1 = 0.05 + 0.1 * unit(rng), f2 = 0.05 + 0.1 * unit(rng), p1 = 7 * unit(rng), p2 = 7 * unit(rng);
  for (int pass = 0; pass < 2; ++pass) {
    const UvMap before = uv.clone();
    for (int y = 1; y + 1 < uv.height(); ++y)
      for (int x = 1; x + 1 < uv.width(); ++x) {
        if (before.part.at<uint8_t>(y, x) || fg.at<uint8_t>(y, x)) continue;
        if (std::sin(x * f1 + p1) * std::sin(y * f2 + p2) <= 0) continue;
        for (const cv::Point d : {cv::Point(1, 0), cv::Point(-1, 0), cv::Point(0, 1), cv::Point(0, -1)}) {
          const int part = before.part.at<uint8_t>(y + d.y, x + d.x);
          if (!part) continue;
          uv.part.at<uint8_t>(y, x) = static_cast<uint8_t>(part);
          uv.uv.at<cv::Vec2f>(y, x) = before.uv.at<cv::Vec2f>(y + d.y, x + d.x);
          break;
        }
      }
  }
}

// DensePose-like raw UVs: the body only, with the defects real estimates have.
UvMap rawMap(const SynthParams& p, int t, const std::vector<Element>& elements, const Raster& r, const cv::Mat& fg) {
  Rng rng(p.seed * 1000003ull + static_cast<uint64_t>(t) * 7919ull + 1);
  Unit unit(0, 1);
  UvMap uv = bodyUvs(p, elements, r, rng, unit);
  if (p.noise <= 0) return uv;
  bleedLabels(uv, p.noise, rng, unit);
  punchHoles(uv, p.noise, fg, rng);
  spillPastOutline(uv, fg, rng, unit);
  uv.uv.setTo(cv::Scalar(0, 0), uv.part == 0);
  return uv;
}

}  // namespace

// ------------------------------------------------------------------------ SynthScene

SynthScene::SynthScene(const SynthParams& params) : params_(params), atlas_(AtlasLayout::densePose(params.tile)) {
  params_.validate();
  texture_ = synthTexture(atlas_, params_.seed);
}

SynthFrame SynthScene::frame(int t) const {
  const std::vector<Element> elements = pose(params_, t);
  const cv::Size size(params_.width, params_.height);
  const Raster r = rasterize(elements, size);
  SynthFrame f;
  f.element = r.element;
  f.local = r.local;
  f.truth = chartMap(elements, r.element, r.local);
  f.raw = rawMap(params_, t, elements, r, f.mask());
  return f;
}

void SynthScene::flow(int t, const SynthFrame& a, const SynthFrame& b, cv::Mat& flow, cv::Mat& occlusion) const {
  const std::vector<Element> next = pose(params_, t + 1);
  flow = cv::Mat(a.element.size(), CV_32FC2, cv::Scalar(0, 0));
  occlusion = cv::Mat(a.element.size(), CV_8UC1, cv::Scalar(255));
  const int w = a.element.cols, h = a.element.rows;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int id = a.element.at<uint8_t>(y, x);
      if (!id) continue;
      const cv::Vec2f sr = a.local.at<cv::Vec2f>(y, x);
      const cv::Point2d to = forward(next[id - 1], sr[0], sr[1]);
      flow.at<cv::Vec2f>(y, x) = cv::Vec2f(static_cast<float>(to.x - (x + 0.5)), static_cast<float>(to.y - (y + 0.5)));
      // Followable when all four pixels around the target show the same element and part.
      const double qx = to.x - 0.5, qy = to.y - 0.5;
      const int x0 = static_cast<int>(std::floor(qx)), y0 = static_cast<int>(std::floor(qy));
      if (x0 < 0 || y0 < 0 || x0 + 1 >= w || y0 + 1 >= h) continue;
      const int part = a.truth.part.at<uint8_t>(y, x);
      bool visible = true;
      for (int dy = 0; dy <= 1 && visible; ++dy)
        for (int dx = 0; dx <= 1 && visible; ++dx)
          visible = b.element.at<uint8_t>(y0 + dy, x0 + dx) == id && b.truth.part.at<uint8_t>(y0 + dy, x0 + dx) == part;
      if (visible) occlusion.at<uint8_t>(y, x) = 0;
    }
}

}  // namespace tuv
