#include "host/networks/phase_one.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "host/core/errors.hpp"
#include "host/nn/layer_shapes.hpp"

namespace tuv {

namespace {
namespace ol = official_loss;
}  // namespace

PhaseOne::PhaseOne(TensorPool& pool, Generator& g, Discriminator& spatial, Discriminator& temporal,
                   const AdamOptions& options, Variant variant, bool foregroundUvLoss)
    : pool_(pool),
      g_(g),
      spatial_(spatial),
      temporal_(temporal),
      variant_(variant),
      foregroundUvLoss_(foregroundUvLoss),
      adamG_(pool, options, g.parameters()),
      adamSpatial_(pool, options, spatial.parameters()),
      adamTemporal_(pool, options, temporal.parameters()),
      channels_(pool.device()),
      elementwise_(pool.device()),
      background_(pool.device(), 1),
      crossEntropy_(pool),
      l2_(pool, Distance::L2),
      gradient_(pool),
      spatialSmooth_(pool, Smoothness::Spatial),
      temporalSmooth_(pool, Smoothness::Temporal),
      secondSmooth_(pool, Smoothness::SecondOrder),
      errorChange_(pool, Smoothness::Temporal),
      mask_(pool.device()),
      adversary_(pool) {
  if (g.shape().parts != kPartClasses) throw Error("phase one: a generator of the 25 DensePose parts expected");
  if (spatial.shape().inputChannels != 2 || temporal.shape().inputChannels != 6)
    throw Error("phase one: D_s takes 2 channels (U, V) and D_t 6 (a triplet of U, V)");
}

void framesSideBySide(TensorPool& pool, const Tensor& frames, double scale, Tensor& out) {
  const int64_t b = frames.shape()[0] / 3;
  std::vector<int64_t> one = frames.shape();
  one[0] = b;
  Tensor f0(pool, one), f1(pool, one), f2(pool, one);
  copyItems(frames, 0, f0, 0, b);
  copyItems(frames, b, f1, 0, b);
  copyItems(frames, 2 * b, f2, 0, b);
  Channels(pool.device()).concat({&f0, &f1, &f2}, out);
  Elementwise(pool.device()).scale(out, scale, out);
}

void accumulateFramesApart(TensorPool& pool, const Tensor& dTriplet, double scale, Tensor& dFrames) {
  const int64_t b = dTriplet.shape()[0];
  std::vector<int64_t> one = dFrames.shape();
  one[0] = b;
  Tensor d0(pool, one), d1(pool, one), d2(pool, one), frame(pool, one);
  Channels(pool.device()).split(dTriplet, {&d0, &d1, &d2});
  Elementwise elementwise(pool.device());
  const Tensor* pieces[] = {&d0, &d1, &d2};
  for (int k = 0; k < 3; ++k) {
    copyItems(dFrames, k * b, frame, 0, b);
    elementwise.accumulate(frame, *pieces[k], scale);
    copyItems(frame, 0, dFrames, k * b, b);
  }
}

// The real triplets for D_t: the U, V of batch.real side by side, in 0..255.
void PhaseOne::realTriplets(const Tensor& real, Tensor& out) {
  std::vector<int64_t> one = real.shape(), two = real.shape();
  one[1] = 1;
  two[1] = 2;
  Tensor parts(pool_, one), uv(pool_, two);
  channels_.split(real, {&parts, &uv});
  framesSideBySide(pool_, uv, ol::kUvScale, out);
}

// The supervised terms and D_s on the first frame of each triplet (the official [:batch_size]):
// into dUv0 and dLogits0 (B items).
void PhaseOne::firstFrameTerms(const Tensor& uv0, const Tensor& target0, const Tensor& logits0, const Tensor& parts0,
                               const Tensor* foreground0, const Tensor* ceWeight0, const LossSchedule& schedule,
                               Tensor& dUv0, Tensor& dLogits0) {
  losses_.l2 = l2_.forward(uv0, target0, foreground0);
  l2_.backward(uv0, target0, foreground0, schedule[Term::L2], dUv0);
  losses_.gradient = gradient_.forward(uv0, target0);
  gradient_.backward(uv0, target0, schedule[Term::Gradient], dUv0, GradientMode::Accumulate);
  losses_.crossEntropy = crossEntropy_.forward(logits0, parts0, ceWeight0);
  crossEntropy_.backward(logits0, parts0, ceWeight0, schedule[Term::CrossEntropy], dLogits0);
  Tensor dGan(pool_, uv0.shape());
  losses_.ganSpatial = adversary_.term(spatial_, uv0, 1, schedule[Term::SpatialGan], &dGan);
  elementwise_.accumulate(dUv0, dGan);
  adversary_.discriminatorLoss(spatial_, target0, uv0, losses_.discSpatial);  // the official updates D_s with G
}

// V2/V3: the smoothness terms on all three frames, masked as the official (from G's own parts),
// and D_t's adversarial term on the triplet's U, V in 0..255, as the official feeds it; into dUv
// (3B items).
void PhaseOne::tripletTerms(const Tensor& uv, const Tensor& logits, const LossSchedule& schedule, Tensor& dUv) {
  std::vector<int64_t> one = uv.shape(), six = uv.shape();
  one[1] = 1;
  six[0] /= 3;
  six[1] = 6;
  Tensor predicted(pool_, one), mask(pool_, one);
  mask_.partsFromLogits(logits, predicted);
  mask_.fromParts(predicted, mask);
  const double w = schedule[Term::Smoothness];
  losses_.spatialSmoothness = spatialSmooth_.forward(uv, &mask);
  spatialSmooth_.backward(uv, &mask, ol::kSpatialSmoothness * w, dUv, GradientMode::Accumulate);
  losses_.temporalSmoothness = temporalSmooth_.forward(uv, &mask);
  temporalSmooth_.backward(uv, &mask, ol::kTemporalSmoothness * w, dUv, GradientMode::Accumulate);
  losses_.secondOrderSmoothness = secondSmooth_.forward(uv, &mask);
  secondSmooth_.backward(uv, &mask, ol::kSecondOrderSmoothness * w, dUv, GradientMode::Accumulate);
  Tensor fakeTriplet(pool_, six), dFake(pool_, six);
  framesSideBySide(pool_, uv, ol::kUvScale, fakeTriplet);
  losses_.ganTemporal = adversary_.term(temporal_, fakeTriplet, 1, schedule[Term::TemporalGan], &dFake);
  accumulateFramesApart(pool_, dFake, ol::kUvScale, dUv);
}

// The temporal L2 on the triplets' frames t, t+1: sum of m_t m_t+1 ((u_t+1 - u_t) - (p_t+1 - p_t))^2,
// G's U, V u against P^f's p, which is the temporal smoothness of the error u - p, weighted as
// the L2 (x 255^2), into dUv (3B items; the error's gradient is the U, V's). With
// temporalL2OfResidual, the same term again where the raw IUV covers the pixel in both frames,
// with G's base (Generator::uvBase) for p: there G's change is pulled halfway to its base's.
// (The base term alone, P^f's only where the raw IUV covers neither frame, left the pixels it
// covers in one frame free, at the edge of the raw support, where the base jumps to 0: drift 5.0.)
void PhaseOne::temporalL2Term(const TripletBatch& batch, const Tensor& uv, const Tensor* foreground,
                              const LossSchedule& schedule, Tensor& dUv) {
  const double weight = schedule[Term::TemporalL2];
  Tensor ofTarget = errorChange(uv, batch.uv, foreground, weight, dUv);
  if (!schedule.temporalL2OfResidual) {
    losses_.temporalL2 = std::move(ofTarget);
    return;
  }
  Tensor covered = rawCoverage(batch.input);
  if (foreground) elementwise_.multiply(covered, *foreground, covered);
  const Tensor ofBase = errorChange(uv, g_.uvBase(), &covered, weight, dUv);
  losses_.temporalL2 = Tensor(pool_, ofBase.shape());
  elementwise_.add(ofBase, ofTarget, losses_.temporalL2);
}

Tensor PhaseOne::errorChange(const Tensor& uv, const Tensor& reference, const Tensor* mask, double weight,
                             Tensor& dUv) {
  Tensor error(pool_, uv.shape());
  elementwise_.scale(uv, 1, error);
  elementwise_.accumulate(error, reference, -1);
  errorChange_.backward(error, mask, weight, dUv, GradientMode::Accumulate);
  return errorChange_.forward(error, mask);
}

// 1 where the raw IUV of G's input (frame t's one-hot background, its first channel) covers the
// pixel, N x 1 x H x W; everywhere for U, V alone.
Tensor PhaseOne::rawCoverage(const Tensor& input) {
  std::vector<int64_t> one = input.shape(), rest = input.shape();
  one[1] = 1;
  rest[1] -= 1;
  Tensor covered(pool_, one);
  covered.fill(1);
  if (!g_.shape().partsIn) return covered;
  Tensor background(pool_, one), others(pool_, rest);
  channels_.split(input, {&background, &others});
  elementwise_.accumulate(covered, background, -1);
  return covered;
}

// 1 + extra where the raw IUV and the target disagree on whether the pixel is the person's (where
// P^f extends the raw support, skirts and hair, or drops DensePose's spill), else 1: N x 1 x H x W.
// G's silhouette is wrong there alone, and those pixels are few in a crop.
Tensor PhaseOne::silhouetteWeight(const TripletBatch& batch, const Tensor& targetBackground, double extra) {
  Tensor change = rawCoverage(batch.input), weight(pool_, targetBackground.shape());
  weight.fill(1);
  elementwise_.accumulate(change, targetBackground);  // covered - person: 0 where they agree, +-1 where not
  elementwise_.accumulate(change, weight, -1);
  elementwise_.multiply(change, change, change);
  elementwise_.accumulate(weight, change, extra);
  return weight;
}

void PhaseOne::step(const TripletBatch& batch, const LossSchedule& schedule) {
  generatorStep(batch, schedule);
  temporalStep(batch);
}

void PhaseOne::generatorStep(const TripletBatch& batch, const LossSchedule& schedule) {
  generatorGradients(batch, schedule);
  applyGenerator();
}

void PhaseOne::applyGenerator() {
  adamG_.step(g_.gradients());
  adamSpatial_.step(spatial_.gradients());
}

void PhaseOne::temporalStep(const TripletBatch& batch) {
  if (variant_ == Variant::V1) return;
  temporalGradients(batch);
  applyTemporal();
}

void PhaseOne::applyTemporal() {
  if (variant_ != Variant::V1) adamTemporal_.step(temporal_.gradients());
}

void PhaseOne::generatorGradients(const TripletBatch& batch, const LossSchedule& schedule) {
  const Nchw s = nchwOf(batch.input, "phase one", "input");
  if (s.n % 3 != 0 || s.n == 0) throw Error("phase one: a batch of whole triplets (3B items) expected");
  const int64_t b = s.n / 3;
  auto shaped = [&](int64_t items, int channels) { return std::vector<int64_t>{items, channels, s.h, s.w}; };
  requireShape(batch.parts, shaped(s.n, 1), "phase one", "target parts");
  requireShape(batch.uv, shaped(s.n, 2), "phase one", "target U, V");
  requireShape(batch.real, shaped(s.n, 3), "phase one", "real triplets");

  Tensor out(pool_, shaped(s.n, kPartClasses + 2)), logits(pool_, shaped(s.n, kPartClasses)), uv(pool_, shaped(s.n, 2));
  g_.forward(batch.input, out);
  channels_.split(out, {&logits, &uv});

  Tensor uv0(pool_, shaped(b, 2)), target0(pool_, shaped(b, 2)), logits0(pool_, shaped(b, kPartClasses));
  Tensor parts0(pool_, shaped(b, 1)), dUv0(pool_, shaped(b, 2)), dLogits0(pool_, shaped(b, kPartClasses));
  copyItems(uv, 0, uv0, 0, b);
  copyItems(batch.uv, 0, target0, 0, b);
  copyItems(logits, 0, logits0, 0, b);
  copyItems(batch.parts, 0, parts0, 0, b);
  Tensor background(pool_, shaped(s.n, 1)), foreground, foreground0;  // the target's, of the 3B items; its parts
  background_.forward(batch.parts, background);
  if (foregroundUvLoss_) {
    foreground = Tensor(pool_, shaped(s.n, 1));
    foreground.fill(1);
    elementwise_.accumulate(foreground, background, -1);
    foreground0 = Tensor(pool_, shaped(b, 1));
    copyItems(foreground, 0, foreground0, 0, b);
  }
  Tensor ceWeight0;
  if (schedule[Term::CrossEntropyOfChange] > 0) {
    const Tensor all = silhouetteWeight(batch, background, schedule[Term::CrossEntropyOfChange]);
    ceWeight0 = Tensor(pool_, shaped(b, 1));
    copyItems(all, 0, ceWeight0, 0, b);
  }
  firstFrameTerms(uv0, target0, logits0, parts0, foregroundUvLoss_ ? &foreground0 : nullptr,
                  schedule[Term::CrossEntropyOfChange] > 0 ? &ceWeight0 : nullptr, schedule, dUv0, dLogits0);

  Tensor dUv(pool_, uv.shape()), dLogits(pool_, logits.shape());
  dUv.fill(0);
  dLogits.fill(0);
  copyItems(dUv0, 0, dUv, 0, b);
  copyItems(dLogits0, 0, dLogits, 0, b);
  if (variant_ != Variant::V1) tripletTerms(uv, logits, schedule, dUv);
  if (schedule[Term::TemporalL2] > 0)
    temporalL2Term(batch, uv, foregroundUvLoss_ ? &foreground : nullptr, schedule, dUv);

  Tensor dOut(pool_, out.shape());
  channels_.concat({&dLogits, &dUv}, dOut);
  g_.backward(dOut, nullptr);
}

void PhaseOne::temporalGradients(const TripletBatch& batch) {
  if (variant_ == Variant::V1) return;
  // The official updates D_t in a session call of its own, after G's: on the new G's output.
  const Nchw s = nchwOf(batch.input, "phase one", "input");
  const int64_t b = s.n / 3;
  auto shaped = [&](int64_t items, int channels) { return std::vector<int64_t>{items, channels, s.h, s.w}; };
  Tensor out(pool_, shaped(s.n, kPartClasses + 2)), logits(pool_, shaped(s.n, kPartClasses)), uv(pool_, shaped(s.n, 2));
  g_.forward(batch.input, out);
  channels_.split(out, {&logits, &uv});
  Tensor fakeTriplet(pool_, shaped(b, 6)), realTriplet(pool_, shaped(b, 6));
  framesSideBySide(pool_, uv, ol::kUvScale, fakeTriplet);
  realTriplets(batch.real, realTriplet);
  adversary_.discriminatorLoss(temporal_, realTriplet, fakeTriplet, losses_.discTemporal);
}

namespace {
const char* const kPrefixes[] = {"g.", "ds.", "dt."};
}  // namespace

void PhaseOne::save(Checkpoint& checkpoint) {
  Model* models[] = {&g_, &spatial_, &temporal_};
  Adam* adams[] = {&adamG_, &adamSpatial_, &adamTemporal_};
  for (int i = 0; i < 3; ++i) {
    saveWeights(*models[i], checkpoint, kPrefixes[i]);
    adams[i]->save(checkpoint, std::string("adam.") + kPrefixes[i]);
  }
}

void PhaseOne::load(const Checkpoint& checkpoint, const fs::path& file) {
  Model* models[] = {&g_, &spatial_, &temporal_};
  Adam* adams[] = {&adamG_, &adamSpatial_, &adamTemporal_};
  std::map<std::string, std::vector<int64_t>> expected;
  for (int i = 0; i < 3; ++i) {
    expected.merge(weightShapes(*models[i], kPrefixes[i]));
    expected.merge(adams[i]->stateShapes(std::string("adam.") + kPrefixes[i]));
  }
  checkCheckpointShapes(file, checkpoint, expected);
  for (int i = 0; i < 3; ++i) {
    adams[i]->load(checkpoint, file, std::string("adam.") + kPrefixes[i]);
    loadWeights(*models[i], checkpoint, file, kPrefixes[i]);
  }
}

}  // namespace tuv
