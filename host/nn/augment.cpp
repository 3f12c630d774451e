#include "host/nn/augment.hpp"

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <string>

#include "host/nn/init.hpp"
#include "host/nn/layer_shapes.hpp"

namespace tuv {

namespace {
constexpr int kCropFields = 3;    // a window's source, y, x; CROP_FIELDS
constexpr int kAffineFields = 5;  // an f's kind and four values; AFFINE_FIELDS
constexpr double kPi = 3.14159265358979323846;

std::string augmentBuildOptions() {
  return buildOptions({{"CROP_FIELDS", kCropFields},
                       {"AFFINE_FIELDS", kAffineFields},
                       {"IUV_CHANNELS", kIuvChannels},
                       {"AFFINE_SCALE", static_cast<int>(AffineKind::Scale)},
                       {"AFFINE_ROTATE", static_cast<int>(AffineKind::Rotate)},
                       {"AFFINE_SHIFT", static_cast<int>(AffineKind::Shift)}});
}

// One axis of the official scaling: the resize's length int(length scale) (Python's int()
// truncates) and the resize index output index 0 reads: the centre of a larger resize, a
// smaller one centred on zeros.
struct ScaledAxis {
  int size, offset;
};
ScaledAxis scaledAxis(int length, double scale) {
  const int size = static_cast<int>(length * scale);
  return {size, size > length ? (size - length) / 2 : -((length - size) / 2)};
}

int wrapped(int shift, int length) { return ((shift % length) + length) % length; }

std::string imageText(size_t n) { return "augment: f of image " + std::to_string(n) + ": "; }

void checkParams(const AffineParams& f, int h, int w, size_t n) {
  const int kind = static_cast<int>(f.kind);
  if (kind < 0 || kind > static_cast<int>(AffineKind::Shift))
    throw Error(imageText(n) + "kind " + std::to_string(kind) + " is not one of identity, scale, rotate, shift");
  struct Scale {
    double value;
    const char* name;
    int length;
  };
  for (const Scale& a : {Scale{f.rowScale, "row scale", h}, Scale{f.colScale, "column scale", w}}) {
    const std::string text = imageText(n) + a.name + " " + std::to_string(a.value);
    if (!(std::isfinite(a.value) && a.value > 0)) throw Error(text + " is not a positive number");
    // A resize of no pixel is nothing; the kernel's box indices, (2 r + 1) length, stay ints.
    if (a.length * a.value < 1 || 2.0 * a.length * a.value * a.length >= INT_MAX)
      throw Error(text + " resizes " + std::to_string(a.length) + " pixels to none or too many");
  }
  for (const auto& [value, name] :
       {std::pair{f.degrees, "angle"}, std::pair{f.centerX, "centre x"}, std::pair{f.centerY, "centre y"}})
    if (!std::isfinite(value)) throw Error(imageText(n) + name + " " + std::to_string(value) + " is not finite");
}

// The kernel's values of f (nn_augment.cl, nn_affine).
std::array<float, kAffineFields> deviceParams(const AffineParams& f, int h, int w) {
  const float kind = static_cast<float>(f.kind);
  switch (f.kind) {
    case AffineKind::Scale: {
      const ScaledAxis rows = scaledAxis(h, f.rowScale), cols = scaledAxis(w, f.colScale);
      return {kind, float(rows.size), float(rows.offset), float(cols.size), float(cols.offset)};
    }
    case AffineKind::Rotate: {
      const double a = f.degrees * kPi / 180;  // cos a - 1 as -2 sin^2(a/2): no cancellation near 0
      return {kind, float(-2 * std::sin(a / 2) * std::sin(a / 2)), float(std::sin(a)), float(f.centerX),
              float(f.centerY)};
    }
    case AffineKind::Shift:
      return {kind, float(wrapped(f.shiftRows, h)), float(wrapped(f.shiftCols, w)), 0, 0};
    default:
      return {kind, 0, 0, 0, 0};
  }
}

// Error unless each window's frames source..source+extra lie among the sources and the h x w
// crop inside them.
void checkWindows(const Nchw& s, const std::vector<CropWindow>& windows, int h, int w, int extra) {
  if (h > s.h || w > s.w)
    throw Error("augment: crops of " + std::to_string(h) + " x " + std::to_string(w) +
                " are larger than the sources' " + std::to_string(s.h) + " x " + std::to_string(s.w));
  for (size_t k = 0; k < windows.size(); ++k) {
    const CropWindow& c = windows[k];
    if (c.source < 0 || c.source + extra >= s.n)
      throw Error("augment: crop " + std::to_string(k) + " reads source " + std::to_string(c.source) +
                  (extra ? " and the " + std::to_string(extra) + " after it" : "") + ", of " + std::to_string(s.n));
    if (c.y < 0 || c.x < 0 || c.y + h > s.h || c.x + w > s.w)
      throw Error("augment: crop " + std::to_string(k) + " at (" + std::to_string(c.y) + ", " + std::to_string(c.x) +
                  ") does not lie inside " + std::to_string(s.h) + " x " + std::to_string(s.w));
  }
}

Nchw iuvOf(const Tensor& t, const char* what) {
  const Nchw s = nchwOf(t, "augment", what);
  if (s.c != kIuvChannels)
    throw Error(std::string("augment: ") + what + " of shape " + shapeText(t.shape()) +
                " is not N x 3 x H x W (I, U, V)");
  return s;
}

// The windows at frame offset t of each draw.
std::vector<CropWindow> windowsAt(const std::vector<TripletDraw>& draws, int t) {
  std::vector<CropWindow> windows;
  for (const TripletDraw& d : draws) windows.push_back({d.window.source + t, d.window.y, d.window.x});
  return windows;
}

// A buffer of at least `bytes`, `values` written into it (blocking: the caller's memory). The
// queue is in order: kernels enqueued before read the old contents.
void uploadTo(Device& device, cl::Buffer& buffer, size_t& capacity, const void* values, size_t bytes) {
  if (bytes == 0) return;
  if (bytes > capacity) {
    device.queue().finish();  // no kernel still reads the old buffer
    buffer = cl::Buffer(device.context(), CL_MEM_READ_ONLY, bytes);
    capacity = bytes;
  }
  device.queue().enqueueWriteBuffer(buffer, CL_TRUE, 0, bytes, values);
}
}  // namespace

std::vector<TripletDraw> drawTriplets(uint64_t seed, int batch, int frames, int height, int width, int cropHeight,
                                      int cropWidth, const TransformRanges& ranges) {
  if (batch < 0) throw Error("augment: a batch of " + std::to_string(batch));
  if (frames < kTripletFrames)
    throw Error("augment: " + std::to_string(frames) + " frames, a triplet needs " + std::to_string(kTripletFrames));
  if (cropHeight <= 0 || cropWidth <= 0 || cropHeight > height || cropWidth > width)
    throw Error("augment: crops of " + std::to_string(cropHeight) + " x " + std::to_string(cropWidth) +
                " do not fit frames of " + std::to_string(height) + " x " + std::to_string(width));
  if (ranges.shift < 0 || ranges.degrees < 0 || !(ranges.scale >= 0 && ranges.scale < 1))
    throw Error("augment: f's ranges: a shift and degrees >= 0 and a scale in 0..1 expected");
  // below(n) draws 0..n-1; a range of 0 still draws (below(1) = 0), so other draws stay put.
  const int shifts = 2 * ranges.shift + 1, permille = int(std::lround(ranges.scale * 1000));
  const int scales = std::max(1, 2 * permille), angles = std::max(1, 2 * ranges.degrees);
  SplitMix64 rng{seed};
  std::vector<TripletDraw> draws(batch);
  for (TripletDraw& d : draws) {
    d.window.source = rng.below(frames - kTripletFrames + 1);
    d.window.y = rng.below(height - cropHeight);
    d.window.x = rng.below(width - cropWidth);
    AffineParams& f = d.f;
    f.shiftRows = rng.below(shifts) - ranges.shift;
    f.shiftCols = rng.below(shifts) - ranges.shift;
    f.rowScale = (1000 - permille + rng.below(scales)) / 1000.0;
    f.colScale = (1000 - permille + rng.below(scales)) / 1000.0;
    f.degrees = rng.below(angles) - ranges.degrees;
    f.centerX = rng.below(height / 3);
    f.centerY = rng.below(width);
    const double shiftSwitch = rng.uniform(), scaleSwitch = rng.uniform(), rotateSwitch = rng.uniform();
    f.kind = scaleSwitch > 0.5    ? AffineKind::Scale
             : rotateSwitch > 0.5 ? AffineKind::Rotate
             : shiftSwitch > 0.2  ? AffineKind::Shift
                                  : AffineKind::Identity;
  }
  return draws;
}

Augment::Augment(TensorPool& pool) : pool_(pool) {
  crop_ = pool.device().kernel("nn_augment.cl", "nn_crop", augmentBuildOptions());
  affine_ = pool.device().kernel("nn_augment.cl", "nn_affine", augmentBuildOptions());
}

void Augment::cropInto(const Tensor& sources, const std::vector<CropWindow>& windows, Tensor& crops, int first) {
  const Nchw s = nchwOf(sources, "augment", "sources"), o = nchwOf(crops, "augment", "crops");
  const int values = static_cast<int>(windows.size()) * o.c * o.h * o.w;
  if (values == 0) return;
  std::vector<cl_int> packed;
  for (const CropWindow& c : windows) packed.insert(packed.end(), {c.source, c.y, c.x});
  uploadTo(pool_.device(), windows_, windowsBytes_, packed.data(), packed.size() * sizeof(cl_int));
  setArgs(crop_, sources.buffer(), s.c, s.h, s.w, windows_, o.h, o.w, values, first, crops.buffer());
  launch(pool_.device().queue(), crop_, values, kLayerLocal);
}

void Augment::crop(const Tensor& sources, const std::vector<CropWindow>& windows, Tensor& crops) {
  const Nchw s = nchwOf(sources, "augment", "sources"), o = nchwOf(crops, "augment", "crops");
  requireShape(crops, {static_cast<int64_t>(windows.size()), s.c, o.h, o.w}, "augment", "crops");
  checkWindows(s, windows, o.h, o.w, 0);
  cropInto(sources, windows, crops, 0);
}

void Augment::cropTriplets(const Tensor& sources, const std::vector<TripletDraw>& draws, Tensor& crops) {
  const Nchw s = nchwOf(sources, "augment", "sources"), o = nchwOf(crops, "augment", "crops");
  requireShape(crops, {kTripletFrames * static_cast<int64_t>(draws.size()), s.c, o.h, o.w}, "augment", "crops");
  std::vector<CropWindow> windows = windowsAt(draws, 0);
  checkWindows(s, windows, o.h, o.w, kTripletFrames - 1);
  for (int t = 1; t < kTripletFrames; ++t) {
    const std::vector<CropWindow> next = windowsAt(draws, t);
    windows.insert(windows.end(), next.begin(), next.end());
  }
  cropInto(sources, windows, crops, 0);
}

void Augment::affine(const Tensor& iuv, const std::vector<AffineParams>& f, Tensor& out) {
  const Nchw s = iuvOf(iuv, "input");
  requireShape(out, iuv.shape(), "augment", "output");
  if (f.size() != static_cast<size_t>(s.n))
    throw Error("augment: " + std::to_string(f.size()) + " f's for " + std::to_string(s.n) + " images");
  std::vector<float> packed;
  for (size_t n = 0; n < f.size(); ++n) {
    checkParams(f[n], s.h, s.w, n);
    const std::array<float, kAffineFields> p = deviceParams(f[n], s.h, s.w);
    packed.insert(packed.end(), p.begin(), p.end());
  }
  const int pixels = s.n * s.plane();
  if (pixels == 0) return;
  uploadTo(pool_.device(), params_, paramsBytes_, packed.data(), packed.size() * sizeof(float));
  setArgs(affine_, iuv.buffer(), params_, s.h, s.w, pixels, out.buffer());
  launch(pool_.device().queue(), affine_, pixels, kLayerLocal);
}

void Augment::realTriplets(const Tensor& sources, const std::vector<TripletDraw>& draws, Tensor& triplets) {
  const Nchw s = iuvOf(sources, "sources"), o = nchwOf(triplets, "augment", "triplets");
  const int64_t b = static_cast<int64_t>(draws.size());
  requireShape(triplets, {kTripletFrames * b, kIuvChannels, o.h, o.w}, "augment", "triplets");
  const std::vector<CropWindow> frames = windowsAt(draws, 0);
  checkWindows(s, frames, o.h, o.w, 0);
  std::vector<AffineParams> fs;
  for (const TripletDraw& d : draws) {
    checkParams(d.f, s.h, s.w, fs.size());
    fs.push_back(d.f);
  }
  if (b == 0) return;
  // x (the start frames, whole), f(x), f(f(x)); then each cropped at the windows.
  std::vector<Tensor> chain;
  for (int t = 0; t < kTripletFrames; ++t) chain.emplace_back(pool_, std::vector<int64_t>{b, kIuvChannels, s.h, s.w});
  std::vector<CropWindow> whole;
  for (const CropWindow& c : frames) whole.push_back({c.source, 0, 0});
  cropInto(sources, whole, chain[0], 0);
  for (int t = 1; t < kTripletFrames; ++t) affine(chain[t - 1], fs, chain[t]);
  std::vector<CropWindow> windows;
  for (int64_t k = 0; k < b; ++k) windows.push_back({static_cast<int>(k), frames[k].y, frames[k].x});
  for (int t = 0; t < kTripletFrames; ++t) cropInto(chain[t], windows, triplets, t * static_cast<int>(b));
}

// ----------------------------------------------------------------- references

std::vector<float> cropReference(const std::vector<float>& sources, const std::vector<int64_t>& shape,
                                 const std::vector<CropWindow>& windows, int h, int w) {
  const int64_t c = shape[1], height = shape[2], width = shape[3];
  std::vector<float> crops;
  for (const CropWindow& win : windows)
    for (int64_t ch = 0; ch < c; ++ch)
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          crops.push_back(sources[((win.source * c + ch) * height + win.y + y) * width + win.x + x]);
  return crops;
}

namespace {
// An image's channel as a function of (row, column), 0 outside: the official zero borders.
struct Channel {
  const double* v;
  int h, w;
  double at(int y, int x) const { return y >= 0 && y < h && x >= 0 && x < w ? v[size_t(y) * w + x] : 0.0; }
};

// The weight of source pixel k in output index r of a resize of `length` to `size`: its
// overlap with [r length / size, (r + 1) length / size), over that interval's length.
double areaWeight(int k, int r, int length, int size) {
  const double scale = double(length) / size;
  return std::max(0.0, std::min(k + 1.0, (r + 1) * scale) - std::max(double(k), r * scale)) / scale;
}

void scaledReference(const Channel* in, const AffineParams& f, int y, int x, double* out) {
  const ScaledAxis rows = scaledAxis(in[0].h, f.rowScale), cols = scaledAxis(in[0].w, f.colScale);
  const int r = y + rows.offset, s = x + cols.offset;
  if (r < 0 || r >= rows.size || s < 0 || s >= cols.size) return;
  const double sy = double(in[0].h) / rows.size, sx = double(in[0].w) / cols.size;
  // I at the footprint's centre, (r + 1/2) length / size: one rounding, exact where it is a whole pixel.
  out[0] = in[0].at(static_cast<int>(std::floor((r + 0.5) * in[0].h / rows.size)),
                    static_cast<int>(std::floor((s + 0.5) * in[0].w / cols.size)));
  for (int c = 1; c < kIuvChannels; ++c)
    for (int k = static_cast<int>(std::floor(r * sy)); k < (r + 1) * sy; ++k)
      for (int l = static_cast<int>(std::floor(s * sx)); l < (s + 1) * sx; ++l)
        out[c] += areaWeight(k, r, in[0].h, rows.size) * areaWeight(l, s, in[0].w, cols.size) * in[c].at(k, l);
}

// cv::getRotationMatrix2D maps a source point p to c + R (p - c), R = [cos sin; -sin cos];
// warpAffine reads the output at q from the source at c + R^T (q - c).
void rotatedReference(const Channel* in, const AffineParams& f, int y, int x, double* out) {
  const double a = f.degrees * kPi / 180, cosA = std::cos(a), sinA = std::sin(a);
  const double dx = x - f.centerX, dy = y - f.centerY;
  const double sx = f.centerX + cosA * dx - sinA * dy, sy = f.centerY + sinA * dx + cosA * dy;
  out[0] = in[0].at(static_cast<int>(std::floor(sy + 0.5)), static_cast<int>(std::floor(sx + 0.5)));
  const int x0 = static_cast<int>(std::floor(sx)), y0 = static_cast<int>(std::floor(sy));
  const double fx = sx - x0, fy = sy - y0;
  for (int c = 1; c < kIuvChannels; ++c)
    out[c] = (1 - fy) * ((1 - fx) * in[c].at(y0, x0) + fx * in[c].at(y0, x0 + 1)) +
             fy * ((1 - fx) * in[c].at(y0 + 1, x0) + fx * in[c].at(y0 + 1, x0 + 1));
}
}  // namespace

std::vector<double> affineReference(const std::vector<double>& iuv, int n, int h, int w,
                                    const std::vector<AffineParams>& f) {
  const size_t plane = size_t(h) * w;
  std::vector<double> out(iuv.size(), 0.0);
  for (int b = 0; b < n; ++b) {
    Channel in[kIuvChannels];
    for (int c = 0; c < kIuvChannels; ++c) in[c] = {iuv.data() + (size_t(b) * kIuvChannels + c) * plane, h, w};
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        double v[kIuvChannels] = {0, 0, 0};
        if (f[b].kind == AffineKind::Scale) {
          scaledReference(in, f[b], y, x, v);
        } else if (f[b].kind == AffineKind::Rotate) {
          rotatedReference(in, f[b], y, x, v);
        } else {
          const bool shift = f[b].kind == AffineKind::Shift;
          const int sy = shift ? wrapped(y - wrapped(f[b].shiftRows, h), h) : y;
          const int sx = shift ? wrapped(x - wrapped(f[b].shiftCols, w), w) : x;
          for (int c = 0; c < kIuvChannels; ++c) v[c] = in[c].at(sy, sx);
        }
        for (int c = 0; c < kIuvChannels; ++c) out[(size_t(b) * kIuvChannels + c) * plane + size_t(y) * w + x] = v[c];
      }
  }
  return out;
}

}  // namespace tuv
