// Losses (host/nn/loss.hpp): each reference gradient against central finite differences of the
// reference loss (double); the device's value and gradient against the reference, overwriting and
// accumulating; the same bits on a second run; masks, the official smoothness mask, refusals.
// Errors are relative per element with a floor at 1e-3 of the largest reference magnitude:
// |a - r| / max(|r|, 1e-3 max|r|) (the gradients of a mean are all O(1 / count)).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <functional>
#include <random>

#include "host/core/errors.hpp"
#include "host/nn/loss.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
size_t countOf(const std::vector<int64_t>& shape) {
  size_t n = 1;
  for (int64_t d : shape) n *= static_cast<size_t>(d);
  return n;
}

// Values uniform in [lo, hi), rounded to float so that the device and the reference see the same inputs.
RefTensor uniform(const std::vector<int64_t>& shape, double lo, double hi, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  RefTensor t{shape, std::vector<double>(countOf(shape))};
  for (double& v : t.data) v = static_cast<float>(u(rng));
  return t;
}

// Integers 0..24 (the cross-entropy's classes).
RefTensor classes(const std::vector<int64_t>& shape, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(0, 24);
  RefTensor t{shape, std::vector<double>(countOf(shape))};
  for (double& v : t.data) v = u(rng);
  return t;
}

// t = p + a difference at least 0.05 away from 0 (L1's kink), either sign.
RefTensor awayFrom(const RefTensor& p, uint32_t seed) {
  RefTensor t = uniform(p.shape, 0.05, 1.0, seed);
  for (size_t i = 0; i < t.data.size(); ++i) t.data[i] = static_cast<float>(p.data[i] + (i % 3 ? 1 : -1) * t.data[i]);
  return t;
}

Tensor toDevice(TensorPool& pool, const RefTensor& r) {
  Tensor t(pool, r.shape);
  t.upload(std::vector<float>(r.data.begin(), r.data.end()));
  return t;
}

// The reference loss of x (with its gradient when asked), the other inputs bound.
using RefLoss = std::function<double(const RefTensor& x, std::vector<double>* gradient)>;

// The reference gradient against central differences of the reference loss, h = 1e-5.
double finiteDifferenceError(const RefLoss& loss, RefTensor x) {
  std::vector<double> analytic, fd(x.data.size());
  loss(x, &analytic);
  const double h = 1e-5;
  for (size_t i = 0; i < x.data.size(); ++i) {
    const double keep = x.data[i];
    x.data[i] = keep + h;
    const double up = loss(x, nullptr);
    x.data[i] = keep - h;
    const double down = loss(x, nullptr);
    x.data[i] = keep;
    fd[i] = (up - down) / (2 * h);
  }
  return worstRelative(fd, analytic, scaledFloor(analytic));
}

struct DeviceErrors {
  double value = 0, overwrite = 0, accumulate = 0;
  bool sameBits = false;
};

// The device loss (forward) and its gradient (backward) against the reference at `x`: the value;
// the gradient at weight 0.7 written over NaNs (overwrite must not read them); the gradient at
// weight -1.3 added to values of the gradient's size (accumulate); the same bits on a second run.
DeviceErrors checkDevice(TensorPool& pool, const RefLoss& reference, const RefTensor& x,
                         const std::function<Tensor()>& forward,
                         const std::function<void(double, Tensor&, GradientMode)>& backward) {
  std::vector<double> refGradient;
  const double refValue = reference(x, &refGradient);
  DeviceErrors e;
  const float value = forward().download()[0], again = forward().download()[0];
  e.value = std::abs(value - refValue) / std::abs(refValue);
  Tensor g(pool, x.shape);
  g.upload(std::vector<float>(x.data.size(), NAN));
  backward(0.7, g, GradientMode::Overwrite);
  const std::vector<float> written = g.download();
  std::vector<double> expected(refGradient.size());
  for (size_t i = 0; i < expected.size(); ++i) expected[i] = 0.7 * refGradient[i];
  e.overwrite = worstRelative(written, expected, scaledFloor(expected));
  backward(0.7, g, GradientMode::Overwrite);
  e.sameBits = std::memcmp(&value, &again, sizeof value) == 0 &&
               std::memcmp(written.data(), g.download().data(), written.size() * sizeof(float)) == 0;
  double largest = 0;
  for (double r : refGradient) largest = std::max(largest, std::abs(r));
  const RefTensor before = uniform(x.shape, -largest, largest, 99);
  g.upload(std::vector<float>(before.data.begin(), before.data.end()));
  backward(-1.3, g, GradientMode::Accumulate);
  for (size_t i = 0; i < expected.size(); ++i) expected[i] = before.data[i] - 1.3 * refGradient[i];
  e.accumulate = worstRelative(g.download(), expected, scaledFloor(expected));
  return e;
}

#define CHECK_DEVICE(errors)                                                                        \
  do {                                                                                              \
    const DeviceErrors& e_ = (errors);                                                              \
    INFO("value " << e_.value << " gradient " << e_.overwrite << " accumulated " << e_.accumulate); \
    CHECK(e_.value <= 1e-4);                                                                        \
    CHECK(e_.overwrite <= 1e-4);                                                                    \
    CHECK(e_.accumulate <= 1e-4);                                                                   \
    CHECK(e_.sameBits);                                                                             \
  } while (false)
}  // namespace

TEST_CASE("loss: softmax cross-entropy, reference vs finite differences and device vs reference", "[nn]") {
  {
    const RefTensor target = classes({2, 1, 3, 4}, 2);
    const RefLoss ref = [&](const RefTensor& x, std::vector<double>* g) { return crossEntropyReference(x, target, g); };
    const double fd = finiteDifferenceError(ref, uniform({2, 25, 3, 4}, -3, 3, 1));
    INFO("finite differences " << fd);
    CHECK(fd <= 1e-3);
  }
  TensorPool pool(testDevice());
  SoftmaxCrossEntropy ce(pool);
  const RefTensor logits = uniform({2, 25, 16, 16}, -4, 4, 3), target = classes({2, 1, 16, 16}, 4);  // 2 chunks
  Tensor x = toDevice(pool, logits), t = toDevice(pool, target);
  const RefLoss ref = [&](const RefTensor& v, std::vector<double>* g) { return crossEntropyReference(v, target, g); };
  CHECK_DEVICE(checkDevice(
      pool, ref, logits, [&] { return ce.forward(x, t); },
      [&](double w, Tensor& g, GradientMode m) { ce.backward(x, t, w, g, m); }));
}

TEST_CASE("loss: a pixel-weighted cross-entropy, reference vs finite differences and device vs reference", "[nn]") {
  {
    const RefTensor target = classes({2, 1, 3, 4}, 2), weight = uniform({2, 1, 3, 4}, 0, 5, 9);
    const RefLoss ref = [&](const RefTensor& x, std::vector<double>* g) {
      return crossEntropyReference(x, target, g, &weight);
    };
    const double fd = finiteDifferenceError(ref, uniform({2, 25, 3, 4}, -3, 3, 1));
    INFO("finite differences " << fd);
    CHECK(fd <= 1e-3);
  }
  TensorPool pool(testDevice());
  SoftmaxCrossEntropy ce(pool);
  const RefTensor logits = uniform({2, 25, 16, 16}, -4, 4, 3), target = classes({2, 1, 16, 16}, 4);
  RefTensor weight = uniform({2, 1, 16, 16}, 0, 5, 10);
  weight.data[7] = 0;  // a pixel left out
  Tensor x = toDevice(pool, logits), t = toDevice(pool, target), w = toDevice(pool, weight);
  const RefLoss ref = [&](const RefTensor& v, std::vector<double>* g) {
    return crossEntropyReference(v, target, g, &weight);
  };
  CHECK_DEVICE(checkDevice(
      pool, ref, logits, [&] { return ce.forward(x, t, &w); },
      [&](double s, Tensor& g, GradientMode m) { ce.backward(x, t, &w, s, g, m); }));
  // Weights of 1 give the plain cross-entropy's bits.
  Tensor ones(pool, target.shape);
  ones.fill(1);
  CHECK(ce.forward(x, t, &ones).download() == ce.forward(x, t).download());
  Tensor wrong(pool, {2, 1, 16, 8});
  CHECK_THROWS_WITH(ce.forward(x, t, &wrong), Catch::Contains("pixel weight"));
}

TEST_CASE("loss: cross-entropy keeps its digits where one class dominates", "[nn]") {
  TensorPool pool(testDevice());
  SoftmaxCrossEntropy ce(pool);
  RefTensor logits = uniform({1, 25, 4, 4}, -1, 1, 5);
  const RefTensor target = classes({1, 1, 4, 4}, 6);
  for (size_t p = 0; p < 16; ++p) logits.data[static_cast<size_t>(target.data[p]) * 16 + p] = 14;  // softmax ~ 1
  Tensor x = toDevice(pool, logits), t = toDevice(pool, target);
  const RefLoss ref = [&](const RefTensor& v, std::vector<double>* g) { return crossEntropyReference(v, target, g); };
  CHECK_DEVICE(checkDevice(
      pool, ref, logits, [&] { return ce.forward(x, t); },
      [&](double w, Tensor& g, GradientMode m) { ce.backward(x, t, w, g, m); }));
}

TEST_CASE("loss: a cross-entropy target outside 0..24 makes the value NaN and its pixel's gradient 0",
          "[nn][bad-input]") {
  TensorPool pool(testDevice());
  SoftmaxCrossEntropy ce(pool);
  const RefTensor logits = uniform({1, 25, 2, 4}, -2, 2, 7);
  RefTensor target = classes({1, 1, 2, 4}, 8);
  target.data[1] = 25;
  target.data[4] = -1;
  target.data[6] = 2.5;
  Tensor x = toDevice(pool, logits), t = toDevice(pool, target), g(pool, logits.shape);
  CHECK(std::isnan(ce.forward(x, t).download()[0]));
  ce.backward(x, t, 1.0, g, GradientMode::Overwrite);
  std::vector<double> ref;
  CHECK(std::isnan(crossEntropyReference(logits, target, &ref)));
  const std::vector<float> dev = g.download();
  for (int c = 0; c < 25; ++c)
    for (int p : {1, 4, 6}) CHECK(dev[c * 8 + p] == 0.0f);
  CHECK(worstRelative(dev, ref, scaledFloor(ref)) <= 1e-4);  // the valid pixels as the reference has them
}

TEST_CASE("loss: BCE with logits, a constant label or a target tensor", "[nn]") {
  const RefTensor target = uniform({3, 1, 4, 5}, 0, 1, 11);
  const RefLoss withTensor = [&](const RefTensor& x, std::vector<double>* g) { return bceReference(x, &target, 0, g); };
  for (double label : {0.0, 1.0}) {
    const RefLoss ref = [&](const RefTensor& x, std::vector<double>* g) { return bceReference(x, nullptr, label, g); };
    const double fd = finiteDifferenceError(ref, uniform({3, 1, 4, 5}, -6, 6, 12));
    INFO("label " << label << " finite differences " << fd);
    CHECK(fd <= 1e-3);
  }
  const double fd = finiteDifferenceError(withTensor, uniform({3, 1, 4, 5}, -6, 6, 13));
  INFO("target tensor finite differences " << fd);
  CHECK(fd <= 1e-3);

  TensorPool pool(testDevice());
  BceWithLogits bce(pool);
  const RefTensor logits = uniform({2, 1, 30, 30}, -20, 20, 14),
                  labels = uniform({2, 1, 30, 30}, 0, 1, 15);  // 8 chunks
  Tensor x = toDevice(pool, logits), t = toDevice(pool, labels);
  for (double label : {0.0, 1.0}) {
    INFO("label " << label);
    const RefLoss ref = [&](const RefTensor& v, std::vector<double>* g) { return bceReference(v, nullptr, label, g); };
    CHECK_DEVICE(checkDevice(
        pool, ref, logits, [&] { return bce.forward(x, label); },
        [&](double w, Tensor& g, GradientMode m) { bce.backward(x, label, w, g, m); }));
  }
  const RefLoss ref = [&](const RefTensor& v, std::vector<double>* g) { return bceReference(v, &labels, 0, g); };
  CHECK_DEVICE(checkDevice(
      pool, ref, logits, [&] { return bce.forward(x, t); },
      [&](double w, Tensor& g, GradientMode m) { bce.backward(x, t, w, g, m); }));
}

TEST_CASE("loss: L2 and L1, without a mask, with a full mask and with one broadcast over channels", "[nn]") {
  TensorPool pool(testDevice());
  const RefTensor pred = uniform({2, 3, 16, 12}, -1, 1, 21), target = awayFrom(pred, 22);  // 1152: 5 chunks
  const RefTensor full = uniform(pred.shape, 0, 1, 23), broadcast = uniform({2, 1, 16, 12}, 0, 1, 24);
  Tensor p = toDevice(pool, pred), t = toDevice(pool, target), mFull = toDevice(pool, full),
         mBroadcast = toDevice(pool, broadcast);
  for (Distance kind : {Distance::L2, Distance::L1})
    for (int which = 0; which < 3; ++which) {
      const RefTensor* mask = which == 0 ? nullptr : which == 1 ? &full : &broadcast;
      const Tensor* deviceMask = which == 0 ? nullptr : which == 1 ? &mFull : &mBroadcast;
      INFO((kind == Distance::L2 ? "L2" : "L1") << " mask " << which);
      const RefLoss ref = [&](const RefTensor& x, std::vector<double>* g) {
        return distanceReference(kind, x, target, mask, g);
      };
      const double fd = finiteDifferenceError(ref, pred);
      INFO("finite differences " << fd);
      CHECK(fd <= 1e-3);
      DistanceLoss loss(pool, kind);
      CHECK_DEVICE(checkDevice(
          pool, ref, pred, [&] { return loss.forward(p, t, deviceMask); },
          [&](double w, Tensor& g, GradientMode m) { loss.backward(p, t, deviceMask, w, g, m); }));
    }
}

TEST_CASE("loss: a masked mean divides by the element count, not by the mask's sum, and L1's gradient at 0 is 0",
          "[nn]") {
  TensorPool pool(testDevice());
  // p - t = 1 everywhere, the mask 1 on half the pixels: 0.5 (the mask's sum would give 1)
  const std::vector<int64_t> shape{2, 2, 4, 4};
  RefTensor pred{shape, std::vector<double>(64, 1.0)}, target{shape, std::vector<double>(64, 0.0)};
  RefTensor mask{{2, 1, 4, 4}, std::vector<double>(32, 0.0)}, zeros = mask;
  for (size_t i = 0; i < 32; i += 2) mask.data[i] = 1;
  Tensor p = toDevice(pool, pred), t = toDevice(pool, target), m = toDevice(pool, mask), z = toDevice(pool, zeros);
  for (Distance kind : {Distance::L2, Distance::L1}) {
    DistanceLoss loss(pool, kind);
    CHECK(loss.forward(p, t, &m).download()[0] == 0.5f);
    CHECK(loss.forward(p, t, &z).download()[0] == 0.0f);  // a zero mask: 0, not NaN
    CHECK(loss.forward(p, t).download()[0] == 1.0f);
  }
  // equal prediction and target in every other element: L1's gradient there exactly 0
  for (size_t i = 0; i < 64; i += 2) target.data[i] = 1.0;
  Tensor t2 = toDevice(pool, target), g(pool, shape);
  DistanceLoss l1(pool, Distance::L1);
  l1.backward(p, t2, nullptr, 1.0, g);
  const std::vector<float> dev = g.download();
  for (size_t i = 0; i < 64; ++i) CHECK(dev[i] == (i % 2 ? 1.0f / 64 : 0.0f));
}

TEST_CASE("loss: the UV gradient loss (image_gradients of prediction and target, L2)", "[nn]") {
  const RefTensor target = uniform({2, 2, 5, 6}, 0, 1, 31);
  const RefLoss refSmall = [&](const RefTensor& x, std::vector<double>* g) {
    return uvGradientReference(x, target, g);
  };
  const double fd = finiteDifferenceError(refSmall, uniform({2, 2, 5, 6}, 0, 1, 32));
  INFO("finite differences " << fd);
  CHECK(fd <= 1e-3);

  TensorPool pool(testDevice());
  UvGradientLoss loss(pool);
  const RefTensor pred = uniform({2, 2, 16, 16}, 0, 1, 33), ref = uniform({2, 2, 16, 16}, 0, 1, 34);  // 4 chunks
  Tensor p = toDevice(pool, pred), t = toDevice(pool, ref);
  const RefLoss reference = [&](const RefTensor& x, std::vector<double>* g) { return uvGradientReference(x, ref, g); };
  CHECK_DEVICE(checkDevice(
      pool, reference, pred, [&] { return loss.forward(p, t); },
      [&](double w, Tensor& g, GradientMode m) { loss.backward(p, t, w, g, m); }));
  // the target's gradient is the negative of the prediction's (backward with -weight), as the header says
  std::vector<double> dPred, dTarget;
  uvGradientReference(pred, ref, &dPred);
  uvGradientReference(ref, pred, &dTarget);  // the same loss, the roles swapped
  for (size_t i = 0; i < dPred.size(); ++i) CHECK(dTarget[i] == Approx(-dPred[i]).margin(1e-12));
}

TEST_CASE("loss: UV smoothness, spatial, temporal and second order, with and without a mask", "[nn]") {
  const struct {
    Smoothness kind;
    int frames;
  } cases[] = {{Smoothness::Spatial, 3}, {Smoothness::Temporal, 3}, {Smoothness::SecondOrder, 3},
               {Smoothness::Spatial, 1}, {Smoothness::Temporal, 2}, {Smoothness::SecondOrder, 4}};
  TensorPool pool(testDevice());
  for (const auto& c : cases) {
    INFO("kind " << static_cast<int>(c.kind) << " frames " << c.frames);
    const int64_t batch = 2 * c.frames;
    const RefTensor smallUv = uniform({batch, 2, 4, 5}, 0, 1, 41), smallMask = uniform({batch, 1, 4, 5}, 0, 1, 42);
    for (const RefTensor* mask : {static_cast<const RefTensor*>(nullptr), &smallMask}) {
      const RefLoss ref = [&](const RefTensor& x, std::vector<double>* g) {
        return smoothnessReference(c.kind, c.frames, x, mask, g);
      };
      const double fd = finiteDifferenceError(ref, smallUv);
      INFO("mask " << (mask != nullptr) << " finite differences " << fd);
      CHECK(fd <= 1e-3);
    }
    const RefTensor uv = uniform({batch, 2, 12, 12}, 0, 1, 43), mask = uniform({batch, 1, 12, 12}, 0, 1, 44);
    Tensor u = toDevice(pool, uv), m = toDevice(pool, mask);
    UvSmoothness loss(pool, c.kind, c.frames);
    for (bool masked : {false, true}) {
      INFO("mask " << masked);
      const RefLoss ref = [&](const RefTensor& x, std::vector<double>* g) {
        return smoothnessReference(c.kind, c.frames, x, masked ? &mask : nullptr, g);
      };
      const Tensor* dm = masked ? &m : nullptr;
      CHECK_DEVICE(checkDevice(
          pool, ref, uv, [&] { return loss.forward(u, dm); },
          [&](double w, Tensor& g, GradientMode mode) { loss.backward(u, dm, w, g, mode); }));
    }
  }
}

TEST_CASE("loss: the official smoothness mask and the argmax of the part logits equal the reference", "[nn]") {
  TensorPool pool(testDevice());
  // part maps of blocks (parts 0, 2, 5, 9, 10 in 6 x 6 squares, shifted per item) so that both 0s and 1s appear
  const std::vector<int64_t> shape{3, 1, 20, 24};
  RefTensor parts{shape, std::vector<double>(countOf(shape))};
  const int palette[] = {0, 2, 5, 9, 10, 2, 9};
  for (size_t i = 0; i < parts.data.size(); ++i) {
    const int64_t b = i / 480, y = (i % 480) / 24, x = i % 24;
    parts.data[i] = palette[((y + 2 * b) / 6 + (x + 3 * b) / 6 * 3) % 7];
  }
  SmoothnessMask builder(pool.device());
  Tensor p = toDevice(pool, parts), mask(pool, shape);
  builder.fromParts(p, mask);
  const std::vector<float> dev = mask.download();
  const RefTensor ref = smoothnessMaskReference(parts);
  double ones = 0;
  for (size_t i = 0; i < dev.size(); ++i) {
    CHECK(dev[i] == ref.data[i]);
    ones += ref.data[i];
  }
  INFO("mask ones " << ones << " of " << dev.size());
  CHECK(ones > 20);
  CHECK(ones < dev.size() / 2.0);

  // by hand: part 2 over part 9 (rows 0..9, 10..19), an upward step 2 -> 9 after row 9, the wrap 9 -> 2
  // downward: only rows within 3 of row 9 see a positive difference, so rows 6..12 are 0, the rest 1
  RefTensor halves{{1, 1, 20, 8}, std::vector<double>(160)};
  for (size_t i = 0; i < 160; ++i) halves.data[i] = i / 8 < 10 ? 2 : 9;
  Tensor h = toDevice(pool, halves), hMask(pool, halves.shape);
  builder.fromParts(h, hMask);
  const std::vector<float> hDev = hMask.download();
  const RefTensor hRef = smoothnessMaskReference(halves);
  for (size_t i = 0; i < 160; ++i) {
    const size_t row = i / 8;
    CHECK(hRef.data[i] == (row >= 6 && row <= 12 ? 0.0 : 1.0));
    CHECK(hDev[i] == hRef.data[i]);
  }

  const RefTensor logits = uniform({2, 25, 5, 7}, -3, 3, 51);
  Tensor x = toDevice(pool, logits), argmax(pool, {2, 1, 5, 7});
  builder.partsFromLogits(x, argmax);
  const std::vector<float> got = argmax.download();
  const RefTensor want = partsFromLogitsReference(logits);
  for (size_t i = 0; i < got.size(); ++i) CHECK(got[i] == want.data[i]);
}

TEST_CASE("loss: tensors of other shapes, bad labels and too few frames are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  Tensor logits(pool, {2, 25, 4, 4}), logits24(pool, {2, 24, 4, 4}), target(pool, {2, 1, 4, 4}),
      target2(pool, {2, 2, 4, 4}), grad(pool, {2, 25, 4, 3}), empty(pool, {0, 2, 4, 4});
  SoftmaxCrossEntropy ce(pool);
  CHECK_THROWS_AS(ce.forward(logits24, target), Error);
  CHECK_THROWS_AS(ce.forward(logits, target2), Error);
  CHECK_THROWS_AS(ce.backward(logits, target, 1, grad), Error);

  BceWithLogits bce(pool);
  CHECK_THROWS_AS(bce.forward(target, 2.0), Error);
  CHECK_THROWS_AS(bce.forward(target, -0.5), Error);
  CHECK_THROWS_AS(bce.forward(target, target2), Error);
  CHECK_THROWS_AS(bce.forward(empty, 1.0), Error);

  DistanceLoss l2(pool, Distance::L2);
  Tensor mask3(pool, {2, 3, 4, 4}), uv(pool, {6, 2, 4, 4}), uvGrad(pool, {6, 2, 4, 5}), uvMask(pool, {6, 2, 4, 4});
  CHECK_THROWS_AS(l2.forward(target2, target), Error);
  CHECK_THROWS_AS(l2.forward(target2, target2, &mask3), Error);
  CHECK_THROWS_AS(l2.backward(target2, target2, nullptr, 1, target), Error);

  UvGradientLoss gradient(pool);
  CHECK_THROWS_AS(gradient.forward(uv, uvGrad), Error);
  CHECK_THROWS_AS(gradient.forward(empty, empty), Error);

  CHECK_THROWS_AS(UvSmoothness(pool, Smoothness::SecondOrder, 2), Error);
  CHECK_THROWS_AS(UvSmoothness(pool, Smoothness::Temporal, 1), Error);
  UvSmoothness temporal(pool, Smoothness::Temporal, 4);
  CHECK_THROWS_AS(temporal.forward(uv), Error);  // a batch of 6 is not 4 frames
  UvSmoothness spatial(pool, Smoothness::Spatial, 3);
  CHECK_THROWS_AS(spatial.forward(uv, &uvMask), Error);  // the mask has one channel
  CHECK_THROWS_AS(spatial.backward(uv, nullptr, 1, uvGrad), Error);

  SmoothnessMask builder(pool.device());
  CHECK_THROWS_AS(builder.fromParts(target2, target2), Error);
  CHECK_THROWS_AS(builder.partsFromLogits(logits24, target), Error);
}

}  // namespace tuv::test
