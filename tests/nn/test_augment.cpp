// Training data augmentation (host/nn/augment.hpp): crops bit for bit against the host
// reference, the seeded draws (reproducible, the official distributions), the reference's f
// against OpenCV as the official code calls it, the device's f against the reference (U, V
// relative with a floor of 1e-3; I exactly: a part index is copied, never computed), identity
// parameters bit for bit, the real triplets, refusals.
#include <catch2/catch.hpp>

#include <map>
#include <set>

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/nn/augment.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
// IUV images: I a part 0..24, U and V in [0, 1].
std::vector<float> randomIuv(int n, int h, int w, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0, 1);
  std::vector<float> v(size_t(n) * kIuvChannels * h * w);
  for (size_t i = 0; i < v.size(); ++i)
    v[i] = i / (size_t(h) * w) % kIuvChannels == 0 ? float(std::uniform_int_distribution<int>(0, 24)(rng)) : u(rng);
  return v;
}

// The f's of each kind (AffineParams' fields in order: kind, scales, angle, centre, shifts).
AffineParams scaling(double rows, double cols) { return {AffineKind::Scale, rows, cols}; }
AffineParams rotation(double degrees, double x, double y) { return {AffineKind::Rotate, 1, 1, degrees, x, y}; }
AffineParams shift(int rows, int cols) { return {AffineKind::Shift, 1, 1, 0, 0, 0, rows, cols}; }

// Channel c of image b of an N x 3 x H x W tensor.
template <class T>
std::vector<T> channelOf(const std::vector<T>& v, int b, int c, int plane) {
  const auto begin = v.begin() + (size_t(b) * kIuvChannels + c) * plane;
  return {begin, begin + plane};
}

// The official scaling() and rotate_image() of 5.model_training/0.training_with_UV.py in
// OpenCV, on one H x W x 3 image.
cv::Mat officialScaling(const cv::Mat& img, double xScale, double yScale) {
  cv::Mat s;
  cv::resize(img, s, cv::Size(int(img.cols * yScale), int(img.rows * xScale)), 0, 0, cv::INTER_AREA);
  if (s.rows > img.rows) s = s.rowRange((s.rows - img.rows) / 2, (s.rows - img.rows) / 2 + img.rows);
  if (s.cols > img.cols) s = s.colRange((s.cols - img.cols) / 2, (s.cols - img.cols) / 2 + img.cols);
  cv::Mat out = cv::Mat::zeros(img.size(), img.type());
  s.copyTo(out(cv::Rect((img.cols - s.cols) / 2, (img.rows - s.rows) / 2, s.cols, s.rows)));
  return out;
}
cv::Mat officialRotation(const cv::Mat& img, cv::Point2f center, double angle) {
  cv::Mat out;
  cv::warpAffine(img, out, cv::getRotationMatrix2D(center, angle, 1.0), img.size(), cv::INTER_LINEAR);
  return out;
}

cv::Mat toMat(const std::vector<double>& chw, int h, int w) {
  cv::Mat m(h, w, CV_32FC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) m.at<cv::Vec3f>(y, x)[c] = float(chw[(size_t(c) * h + y) * w + x]);
  return m;
}
}  // namespace

TEST_CASE("augment: crops and triplet crops equal the host reference bit for bit", "[nn]") {
  TensorPool pool(testDevice());
  Augment augment(pool);
  const std::vector<int64_t> shape = {5, 4, 13, 17};
  const std::vector<float> values = randomFloats(5 * 4 * 13 * 17, 51);
  Tensor sources = Tensor::fromHost(pool, {shape, values});
  // The corners, a repeated window, one at the last row and column.
  const std::vector<CropWindow> windows = {{0, 0, 0}, {4, 13 - 6, 17 - 7}, {2, 3, 5}, {2, 3, 5}, {1, 7, 0}};
  Tensor crops(pool, {5, 4, 6, 7});
  augment.crop(sources, windows, crops);
  CHECK(crops.download() == cropReference(values, shape, windows, 6, 7));

  const std::vector<TripletDraw> draws = drawTriplets(7, 6, 5, 13, 17, 6, 7);
  std::vector<CropWindow> frameMajor;
  for (int t = 0; t < 3; ++t)
    for (const TripletDraw& d : draws) frameMajor.push_back({d.window.source + t, d.window.y, d.window.x});
  Tensor triplets(pool, {18, 4, 6, 7});
  augment.cropTriplets(sources, draws, triplets);
  CHECK(triplets.download() == cropReference(values, shape, frameMajor, 6, 7));
}

TEST_CASE("augment: seeded draws are reproducible, the first one's values fixed", "[nn]") {
  const int batch = 4000, frames = 121, h = 64, w = 48, crop = 32;
  const std::vector<TripletDraw> a = drawTriplets(2024, batch, frames, h, w, crop, crop);
  const std::vector<TripletDraw> b = drawTriplets(2024, batch, frames, h, w, crop, crop);
  const std::vector<TripletDraw> other = drawTriplets(2025, batch, frames, h, w, crop, crop);
  const auto same = [](const TripletDraw& x, const TripletDraw& y) {
    return x.window.source == y.window.source && x.window.y == y.window.y && x.window.x == y.window.x &&
           x.f.kind == y.f.kind && x.f.rowScale == y.f.rowScale && x.f.colScale == y.f.colScale &&
           x.f.degrees == y.f.degrees && x.f.centerX == y.f.centerX && x.f.centerY == y.f.centerY &&
           x.f.shiftRows == y.f.shiftRows && x.f.shiftCols == y.f.shiftCols;
  };
  size_t equal = 0, equalOther = 0;
  for (int i = 0; i < batch; ++i) {
    equal += same(a[i], b[i]);
    equalOther += same(a[i], other[i]);
  }
  CHECK(equal == size_t(batch));
  CHECK(equalOther < 10);

  // The generator is fixed by its definition: these are the first draw's values everywhere.
  CHECK(a[0].window.source == 74);
  CHECK(a[0].window.y == 3);
  CHECK(a[0].window.x == 4);
  CHECK(a[0].f.kind == AffineKind::Scale);
  CHECK(a[0].f.rowScale == 1.01);
  CHECK(a[0].f.colScale == 0.927);
  CHECK((a[0].f.shiftRows == -3 && a[0].f.shiftCols == 2 && a[0].f.degrees == 0));
  CHECK((a[0].f.centerX == 3 && a[0].f.centerY == 20));
}

TEST_CASE("augment: the draws follow the official distributions", "[nn]") {
  const int batch = 4000, frames = 121, h = 64, w = 48, crop = 32;
  const std::vector<TripletDraw> a = drawTriplets(2024, batch, frames, h, w, crop, crop);
  std::map<AffineKind, int> kinds;
  std::set<int> sources, ys, xs, shifts, degrees, centerXs, centerYs, scales;
  for (const TripletDraw& d : a) {
    ++kinds[d.f.kind];
    sources.insert(d.window.source);
    ys.insert(d.window.y);
    xs.insert(d.window.x);
    shifts.insert(d.f.shiftRows);
    shifts.insert(d.f.shiftCols);
    degrees.insert(int(d.f.degrees));
    CHECK(d.f.degrees == int(d.f.degrees));
    centerXs.insert(int(d.f.centerX));
    centerYs.insert(int(d.f.centerY));
    for (double s : {d.f.rowScale, d.f.colScale}) {
      const int milli = int(std::lround(s * 1000));
      CHECK(s == milli / 1000.0);  // randint(900, 1100) / 1000
      scales.insert(milli);
    }
  }
  // randint(lo, hi) draws lo..hi-1, each of them (4000 draws leave none out but by chance
  // below 1e-8).
  const auto range = [](const std::set<int>& s) { return std::make_tuple(*s.begin(), *s.rbegin(), s.size()); };
  CHECK(range(sources) == std::make_tuple(0, frames - 3, size_t(frames - 2)));
  CHECK(range(ys) == std::make_tuple(0, h - crop - 1, size_t(h - crop)));
  CHECK(range(xs) == std::make_tuple(0, w - crop - 1, size_t(w - crop)));
  CHECK(range(shifts) == std::make_tuple(-3, 3, size_t(7)));
  CHECK(range(degrees) == std::make_tuple(-2, 1, size_t(4)));
  CHECK(range(scales) == std::make_tuple(900, 1099, size_t(200)));
  CHECK(range(centerXs) == std::make_tuple(0, h / 3 - 1, size_t(h / 3)));  // (sic) the column from the height
  CHECK(range(centerYs) == std::make_tuple(0, w - 1, size_t(w)));
  // Scale 1/2, else rotate 1/4, else shift 1/5, else none 1/20 (binomial sd below 0.008).
  const double expected[] = {0.05, 0.5, 0.25, 0.2};
  for (int k = 0; k < 4; ++k) {
    const double share = kinds[AffineKind(k)] / double(batch);
    INFO("kind " << k << ": " << share);
    CHECK(std::abs(share - expected[k]) < 0.04);
  }
  // A crop as large as the frames has one window.
  for (const TripletDraw& d : drawTriplets(3, 50, 4, crop, crop, crop, crop))
    CHECK((d.window.y == 0 && d.window.x == 0));
}

TEST_CASE("augment: f's ranges change what f draws and nothing else", "[nn]") {
  const int batch = 2000, frames = 9, h = 40, w = 40, crop = 16;
  const std::vector<TripletDraw> official = drawTriplets(77, batch, frames, h, w, crop, crop);
  TransformRanges narrow;
  narrow.shift = 1;
  narrow.scale = 0.02;
  narrow.degrees = 5;
  const TransformRanges none{0, 0, 0};
  const std::vector<TripletDraw> a = drawTriplets(77, batch, frames, h, w, crop, crop, narrow);
  const std::vector<TripletDraw> b = drawTriplets(77, batch, frames, h, w, crop, crop, none);
  std::set<int> shifts, degrees, scales;
  for (int i = 0; i < batch; ++i) {
    for (const std::vector<TripletDraw>* other : {&a, &b}) {
      const TripletDraw& d = (*other)[i];
      CHECK((d.window.source == official[i].window.source && d.window.y == official[i].window.y &&
             d.window.x == official[i].window.x && d.f.kind == official[i].f.kind &&
             d.f.centerX == official[i].f.centerX && d.f.centerY == official[i].f.centerY));
    }
    shifts.insert({a[i].f.shiftRows, a[i].f.shiftCols});
    degrees.insert(int(a[i].f.degrees));
    for (double s : {a[i].f.rowScale, a[i].f.colScale}) scales.insert(int(std::lround(s * 1000)));
    CHECK((b[i].f.shiftRows == 0 && b[i].f.shiftCols == 0 && b[i].f.degrees == 0));
    CHECK((b[i].f.rowScale == 1 && b[i].f.colScale == 1));
  }
  const auto range = [](const std::set<int>& s) { return std::make_tuple(*s.begin(), *s.rbegin(), s.size()); };
  CHECK(range(shifts) == std::make_tuple(-1, 1, size_t(3)));
  CHECK(range(degrees) == std::make_tuple(-5, 4, size_t(10)));  // randint(-5, 5)
  CHECK(range(scales) == std::make_tuple(980, 1019, size_t(40)));

  for (TransformRanges bad : {TransformRanges{-1, 0.1, 2}, TransformRanges{3, 1.0, 2}, TransformRanges{3, -0.1, 2},
                              TransformRanges{3, std::nan(""), 2}, TransformRanges{3, 0.1, -2}})
    CHECK_THROWS_WITH(drawTriplets(1, 4, 10, 20, 20, 8, 8, bad), Catch::Contains("f's ranges"));
}

TEST_CASE("augment: the reference's f is the official OpenCV scaling and rotation", "[nn]") {
  // U, V linear ramps: bilinear interpolation of a ramp is exact, so all that differs is
  // warpAffine's position, rounded to 1/1024 and then to 1/32 pixel (AB_BITS, INTER_BITS): off by
  // at most 1/64 + 1/1024 pixel, times the slopes (U: 1/28 + 0.3/36 a pixel) under 7.4e-4. I left
  // out: OpenCV blends it, the reference takes the nearest.
  const int h = 37, w = 29;
  std::vector<double> iuv(3 * h * w);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      iuv[(0 * h + y) * w + x] = 1 + (x + y) % 24;
      iuv[(1 * h + y) * w + x] = double(x) / (w - 1) + 0.3 * y / (h - 1);
      iuv[(2 * h + y) * w + x] = double(y) / (h - 1);
    }
  const cv::Mat img = toMat(iuv, h, w);
  // Pure down- and up-scales: what INTER_AREA computes as the area average.
  for (const auto& [xScale, yScale] : {std::pair{0.9, 0.951}, std::pair{1.099, 1.04}, std::pair{1.0, 0.93}}) {
    const cv::Mat official = officialScaling(img, xScale, yScale);
    const std::vector<double> ref = affineReference(iuv, 1, h, w, {scaling(xScale, yScale)});
    double worst = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 1; c < 3; ++c)
          worst = std::max(worst, std::abs(official.at<cv::Vec3f>(y, x)[c] - ref[(size_t(c) * h + y) * w + x]));
    INFO("scale " << xScale << " x " << yScale << ": largest difference " << worst);
    CHECK(worst <= 1e-5);
  }
  for (const auto& [angle, center] : {std::pair{1.0, cv::Point2f(5, 20)}, std::pair{-2.0, cv::Point2f(11, 3)}}) {
    const cv::Mat official = officialRotation(img, center, angle);
    const std::vector<double> ref = affineReference(iuv, 1, h, w, {rotation(angle, center.x, center.y)});
    double worst = 0;
    // Inside, 2 pixels from the edges: OpenCV blends its border zeros by its quantised weights.
    for (int y = 2; y < h - 2; ++y)
      for (int x = 2; x < w - 2; ++x)
        for (int c = 1; c < 3; ++c)
          worst = std::max(worst, std::abs(official.at<cv::Vec3f>(y, x)[c] - ref[(size_t(c) * h + y) * w + x]));
    INFO("rotation " << angle << " about " << center << ": largest difference " << worst);
    CHECK(worst <= 1e-3);
  }
}

TEST_CASE("augment: the affine f on the device equals the double reference", "[nn]") {
  TensorPool pool(testDevice());
  Augment augment(pool);
  const int h = 21, w = 26;
  const std::vector<AffineParams> fs = {scaling(0.9, 1.099), scaling(1.05, 0.93), scaling(0.95, 0.951),
                                        scaling(1.08, 1.02), rotation(1, 5, 20),  rotation(-2, 0, 25),
                                        shift(3, -2),        AffineParams{}};
  const int n = static_cast<int>(fs.size());
  const std::vector<float> values = randomIuv(n, h, w, 61);
  Tensor iuv = Tensor::fromHost(pool, {{n, 3, h, w}, values}), out(pool, {n, 3, h, w});
  augment.affine(iuv, fs, out);
  const std::vector<float> got = out.download();
  const std::vector<double> ref = affineReference(toDouble(values), n, h, w, fs);
  for (int b = 0; b < n; ++b) {
    const std::vector<float> gotI = channelOf(got, b, 0, h * w);
    const std::vector<double> refI = channelOf(ref, b, 0, h * w);
    std::vector<float> gotUv = channelOf(got, b, 1, h * w), v = channelOf(got, b, 2, h * w);
    std::vector<double> refUv = channelOf(ref, b, 1, h * w), rv = channelOf(ref, b, 2, h * w);
    gotUv.insert(gotUv.end(), v.begin(), v.end());
    refUv.insert(refUv.end(), rv.begin(), rv.end());
    const double worst = worstRelative(gotUv, refUv);
    INFO("image " << b << " (kind " << int(fs[b].kind) << "): U, V worst relative " << worst);
    CHECK(worst <= 1e-4);
    CHECK(std::vector<double>(gotI.begin(), gotI.end()) == refI);
  }
}

TEST_CASE("augment: identity parameters give the input back bit for bit", "[nn]") {
  TensorPool pool(testDevice());
  Augment augment(pool);
  const int h = 15, w = 19;
  const std::vector<AffineParams> fs = {AffineParams{}, scaling(1, 1), rotation(0, 3.7, 11.2), shift(0, 0),
                                        shift(h, -2 * w)};
  const int n = static_cast<int>(fs.size());
  const std::vector<float> values = randomIuv(n, h, w, 71);
  Tensor iuv = Tensor::fromHost(pool, {{n, 3, h, w}, values}), out(pool, {n, 3, h, w});
  augment.affine(iuv, fs, out);
  CHECK(out.download() == values);
  CHECK(affineReference(toDouble(values), n, h, w, fs) == toDouble(values));
}

TEST_CASE("augment: real triplets are (x, f(x), f(f(x))) of one frame, cropped at one window", "[nn]") {
  TensorPool pool(testDevice());
  Augment augment(pool);
  const int s = 4, h = 24, w = 28, ch = 12, cw = 10;
  std::vector<TripletDraw> draws = drawTriplets(81, 6, s, h, w, ch, cw);
  for (int k = 0; k < 4; ++k) draws[k].f.kind = AffineKind(k);  // each kind at least once
  const int b = static_cast<int>(draws.size());
  const std::vector<float> values = randomIuv(s, h, w, 82);
  Tensor sources = Tensor::fromHost(pool, {{s, 3, h, w}, values}), triplets(pool, {3 * b, 3, ch, cw});
  augment.realTriplets(sources, draws, triplets);

  std::vector<double> x;
  std::vector<AffineParams> fs;
  for (const TripletDraw& d : draws) {
    const auto first = values.begin() + size_t(d.window.source) * 3 * h * w;
    x.insert(x.end(), first, first + 3 * h * w);
    fs.push_back(d.f);
  }
  const std::vector<double> once = affineReference(x, b, h, w, fs), twice = affineReference(once, b, h, w, fs);
  std::vector<CropWindow> windows;
  for (int k = 0; k < b; ++k) windows.push_back({k, draws[k].window.y, draws[k].window.x});
  std::vector<double> expected;
  for (const std::vector<double>* chain : {static_cast<const std::vector<double>*>(&x), &once, &twice}) {
    const std::vector<float> c =
        cropReference(std::vector<float>(chain->begin(), chain->end()), {b, 3, h, w}, windows, ch, cw);
    expected.insert(expected.end(), c.begin(), c.end());
  }
  const double worst = worstRelative(triplets.download(), expected);
  INFO("worst relative (I, U, V; floor 1e-3) " << worst);
  CHECK(worst <= 1e-4);
}

TEST_CASE("augment: crops outside the sources and parameters that are not numbers are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  Augment augment(pool);
  CHECK_THROWS_WITH(drawTriplets(1, 4, 10, 20, 20, 21, 8), Catch::Contains("do not fit"));
  CHECK_THROWS_WITH(drawTriplets(1, 4, 2, 20, 20, 8, 8), Catch::Contains("triplet needs 3"));
  CHECK_THROWS_AS(drawTriplets(1, -1, 10, 20, 20, 8, 8), Error);

  Tensor sources(pool, {3, 3, 10, 12}), crops(pool, {1, 3, 4, 5}), big(pool, {1, 3, 11, 5});
  CHECK_THROWS_WITH(augment.crop(sources, {{0, 0, 0}}, big), Catch::Contains("larger than the sources"));
  CHECK_THROWS_WITH(augment.crop(sources, {{3, 0, 0}}, crops), Catch::Contains("source 3"));
  CHECK_THROWS_WITH(augment.crop(sources, {{-1, 0, 0}}, crops), Catch::Contains("source -1"));
  CHECK_THROWS_WITH(augment.crop(sources, {{0, -1, 0}}, crops), Catch::Contains("does not lie inside"));
  CHECK_THROWS_WITH(augment.crop(sources, {{0, 6, 8}}, crops), Catch::Contains("does not lie inside"));
  CHECK_THROWS_WITH(augment.crop(sources, {{0, 0, 0}, {1, 0, 0}}, crops), Catch::Contains("crops"));
  Tensor triplets(pool, {3, 3, 4, 5});
  TripletDraw late;
  late.window = {1, 0, 0};  // frames 1, 2, 3 of 3
  CHECK_THROWS_WITH(augment.cropTriplets(sources, {late}, triplets), Catch::Contains("after it"));

  Tensor iuv(pool, {1, 3, 10, 12}), out(pool, {1, 3, 10, 12}), uvOnly(pool, {1, 2, 10, 12});
  for (const AffineParams& f : {scaling(NAN, 1), scaling(1, -1.05), scaling(0, 1), scaling(0.05, 1),
                                rotation(INFINITY, 1, 1), rotation(1, NAN, 1), rotation(1, 1, -INFINITY)})
    CHECK_THROWS_AS(augment.affine(iuv, {f}, out), Error);
  AffineParams unknown;
  unknown.kind = AffineKind(7);
  CHECK_THROWS_WITH(augment.affine(iuv, {unknown}, out), Catch::Contains("kind 7"));
  CHECK_THROWS_WITH(augment.affine(iuv, {AffineParams{}, AffineParams{}}, out), Catch::Contains("2 f's for 1"));
  CHECK_THROWS_WITH(augment.affine(uvOnly, {AffineParams{}}, uvOnly), Catch::Contains("N x 3 x H x W"));
  TripletDraw bad;
  bad.f = scaling(NAN, 1);
  CHECK_THROWS_WITH(augment.realTriplets(sources, {bad}, triplets), Catch::Contains("row scale"));
}

}  // namespace tuv::test
