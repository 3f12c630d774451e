#include "host/nn/loss.hpp"

#include <climits>
#include <cmath>
#include <limits>
#include <sstream>

#include "host/core/errors.hpp"
#include "host/core/uvmap.hpp"
#include "host/nn/loss_shapes.hpp"

namespace tuv {

using loss_shapes::orderOf;
using loss_shapes::planeOf;
using loss_shapes::withChannels;

namespace {
constexpr int kLossChunk = 256;  // terms per work-item of nn_loss_chunk_sums; LOSS_CHUNK
constexpr size_t kLocal = 64;

constexpr long smoothPartBits() {
  long bits = 0;
  for (int part : official_loss::kSmoothParts) bits |= 1L << part;
  return bits;
}

std::string lossBuildOptions() {
  return buildOptions({{"LOSS_CHUNK", kLossChunk},
                       {"PARTS", kPartClasses},
                       {"SMOOTH_PARTS", smoothPartBits()},
                       {"EDGE_RADIUS", official_loss::kSmoothEdgeRadius}});
}

cl::Kernel lossKernel(Device& device, const char* name) {
  return device.kernel("nn_loss.cl", name, lossBuildOptions());
}

std::string shapeText(const std::vector<int64_t>& shape) {
  std::ostringstream s;
  s << '[';
  for (size_t i = 0; i < shape.size(); ++i) s << (i ? "," : "") << shape[i];
  s << ']';
  return s.str();
}

void requireShape(const char* loss, const char* what, const std::vector<int64_t>& shape,
                  const std::vector<int64_t>& expected) {
  if (shape != expected)
    throw Error(std::string(loss) + ": " + what + " of shape " + shapeText(shape) + ", expected " +
                shapeText(expected));
}

// Not empty, and at most INT_MAX elements (the kernels index with int).
void requireCount(const char* loss, const char* what, const Tensor& t) {
  if (t.count() == 0) throw Error(std::string(loss) + ": " + what + " is empty");
  if (t.count() > INT_MAX) throw Error(std::string(loss) + ": " + what + " has more than 2^31 elements");
}

// An image tensor N x C x H x W, as requireCount.
void requireImage(const char* loss, const char* what, const Tensor& t) {
  if (t.shape().size() != 4)
    throw Error(std::string(loss) + ": " + what + " must be N x C x H x W, not " + shapeText(t.shape()));
  requireCount(loss, what, t);
}

int accumulates(GradientMode mode) { return mode == GradientMode::Accumulate ? 1 : 0; }
int asInt(size_t n) { return static_cast<int>(n); }
}  // namespace

// ---- LossKernels ----------------------------------------------------------------------------

LossKernels::LossKernels(TensorPool& pool, const char* termsKernel, const char* backwardKernel) : pool_(pool) {
  Device& d = pool.device();
  terms_ = lossKernel(d, termsKernel);
  backward_ = lossKernel(d, backwardKernel);
  chunkSums_ = lossKernel(d, "nn_loss_chunk_sums");
  finish_ = lossKernel(d, "nn_loss_finish");
}

Tensor LossKernels::sumTerms(unsigned termsArg, size_t n, double scale) {
  const size_t chunks = (n + kLossChunk - 1) / kLossChunk;
  // terms and partial go back to the pool on return; the in-order queue runs these kernels before any later user
  Tensor terms(pool_, {static_cast<int64_t>(n)}), partial(pool_, {static_cast<int64_t>(chunks)}), value(pool_, {1});
  cl::CommandQueue& q = pool_.device().queue();
  terms_.setArg(termsArg, terms.buffer());
  launch(q, terms_, n, kLocal);
  setArgs(chunkSums_, terms.buffer(), asInt(n), partial.buffer());
  launch(q, chunkSums_, chunks, kLocal);
  setArgs(finish_, partial.buffer(), asInt(chunks), static_cast<float>(scale), value.buffer());
  launch(q, finish_, 1, 1);
  return value;
}

void LossKernels::runBackward(size_t n) { launch(pool_.device().queue(), backward_, n, kLocal); }

// ---- SoftmaxCrossEntropy --------------------------------------------------------------------

namespace {
// logits N x 25 x H x W and a per-pixel tensor (`what`) N x 1 x H x W.
void checkClassLogits(const char* loss, const Tensor& logits, const char* what, const Tensor& perPixel) {
  requireImage(loss, "logits", logits);
  if (logits.shape()[1] != kPartClasses)
    throw Error(std::string(loss) + ": logits of shape " + shapeText(logits.shape()) + " need " +
                std::to_string(kPartClasses) + " channels");
  requireShape(loss, what, perPixel.shape(), withChannels(logits.shape(), 1));
}
}  // namespace

SoftmaxCrossEntropy::SoftmaxCrossEntropy(TensorPool& pool) : LossKernels(pool, "nn_ce_terms", "nn_ce_backward") {}

Tensor SoftmaxCrossEntropy::forward(const Tensor& logits, const Tensor& target, const Tensor* pixelWeight) {
  checkClassLogits("cross-entropy", logits, "target", target);
  if (pixelWeight) requireShape("cross-entropy", "pixel weight", pixelWeight->shape(), target.shape());
  const size_t pixels = target.count();
  setArgs(terms_, logits.buffer(), target.buffer(), pixelWeight ? pixelWeight->buffer() : target.buffer(),
          pixelWeight ? 1 : 0, asInt(pixels), static_cast<int>(planeOf(logits.shape())));
  return sumTerms(6, pixels, 1.0 / pixels);
}

void SoftmaxCrossEntropy::backward(const Tensor& logits, const Tensor& target, double weight, Tensor& dLogits,
                                   GradientMode mode) {
  backward(logits, target, nullptr, weight, dLogits, mode);
}

void SoftmaxCrossEntropy::backward(const Tensor& logits, const Tensor& target, const Tensor* pixelWeight, double weight,
                                   Tensor& dLogits, GradientMode mode) {
  checkClassLogits("cross-entropy", logits, "target", target);
  requireShape("cross-entropy", "gradient", dLogits.shape(), logits.shape());
  if (pixelWeight) requireShape("cross-entropy", "pixel weight", pixelWeight->shape(), target.shape());
  const size_t pixels = target.count();
  setArgs(backward_, logits.buffer(), target.buffer(), pixelWeight ? pixelWeight->buffer() : target.buffer(),
          pixelWeight ? 1 : 0, asInt(pixels), static_cast<int>(planeOf(logits.shape())),
          static_cast<float>(weight / pixels), accumulates(mode), dLogits.buffer());
  runBackward(pixels);
}

// ---- BceWithLogits --------------------------------------------------------------------------

namespace {
void checkBce(const Tensor& logits, const Tensor* target, double label) {
  requireCount("bce", "logits", logits);
  if (target) requireShape("bce", "target", target->shape(), logits.shape());
  if (!target && !(label >= 0 && label <= 1))
    throw Error("bce: the label " + std::to_string(label) + " is outside [0, 1]");
}
}  // namespace

BceWithLogits::BceWithLogits(TensorPool& pool) : LossKernels(pool, "nn_bce_terms", "nn_bce_backward") {}

Tensor BceWithLogits::forward(const Tensor& logits, double label) { return forwardWith(logits, nullptr, label); }
Tensor BceWithLogits::forward(const Tensor& logits, const Tensor& target) { return forwardWith(logits, &target, 0); }
void BceWithLogits::backward(const Tensor& logits, double label, double weight, Tensor& dLogits, GradientMode mode) {
  backwardWith(logits, nullptr, label, weight, dLogits, mode);
}
void BceWithLogits::backward(const Tensor& logits, const Tensor& target, double weight, Tensor& dLogits,
                             GradientMode mode) {
  backwardWith(logits, &target, 0, weight, dLogits, mode);
}

// Without a target tensor the kernels read the label; the logits stand in for the unused buffer.
Tensor BceWithLogits::forwardWith(const Tensor& logits, const Tensor* target, double label) {
  checkBce(logits, target, label);
  const size_t n = logits.count();
  setArgs(terms_, logits.buffer(), target ? target->buffer() : logits.buffer(), target ? 1 : 0,
          static_cast<float>(label), asInt(n));
  return sumTerms(5, n, 1.0 / n);
}

void BceWithLogits::backwardWith(const Tensor& logits, const Tensor* target, double label, double weight,
                                 Tensor& dLogits, GradientMode mode) {
  checkBce(logits, target, label);
  requireShape("bce", "gradient", dLogits.shape(), logits.shape());
  const size_t n = logits.count();
  setArgs(backward_, logits.buffer(), target ? target->buffer() : logits.buffer(), target ? 1 : 0,
          static_cast<float>(label), asInt(n), static_cast<float>(weight / n), accumulates(mode), dLogits.buffer());
  runBackward(n);
}

// ---- DistanceLoss ---------------------------------------------------------------------------

namespace {
const char* distanceName(Distance kind) { return kind == Distance::L2 ? "l2" : "l1"; }

// How the kernels index the mask: maskChannels 1 (a mask) or 0 (none); channels and plane of a
// broadcast mask (for a full-shape one any equal pair does: 1, 1). The shapes are checked.
struct MaskLayout {
  int maskChannels = 0, channels = 1, plane = 1;
};
MaskLayout distanceMask(Distance kind, const Tensor& prediction, const Tensor& target, const Tensor* mask) {
  const char* name = distanceName(kind);
  requireCount(name, "prediction", prediction);
  requireShape(name, "target", target.shape(), prediction.shape());
  MaskLayout layout;
  if (!mask) return layout;
  const std::vector<int64_t>& shape = prediction.shape();
  layout.maskChannels = 1;
  if (mask->shape() == shape) return layout;
  const bool image = shape.size() == 4;
  if (!image || mask->shape() != withChannels(shape, 1))
    throw Error(std::string(name) + ": mask of shape " + shapeText(mask->shape()) + ", expected " + shapeText(shape) +
                (image ? " or " + shapeText(withChannels(shape, 1)) : ""));
  layout.channels = static_cast<int>(shape[1]);
  layout.plane = static_cast<int>(planeOf(shape));
  return layout;
}
}  // namespace

DistanceLoss::DistanceLoss(TensorPool& pool, Distance kind)
    : LossKernels(pool, "nn_distance_terms", "nn_distance_backward"), kind_(kind) {}

Tensor DistanceLoss::forward(const Tensor& prediction, const Tensor& target, const Tensor* mask) {
  const MaskLayout m = distanceMask(kind_, prediction, target, mask);
  const size_t n = prediction.count();
  setArgs(terms_, prediction.buffer(), target.buffer(), mask ? mask->buffer() : prediction.buffer(), mask ? 1 : 0,
          m.maskChannels, m.channels, m.plane, asInt(n), kind_ == Distance::L1 ? 1 : 0);
  return sumTerms(9, n, 1.0 / n);
}

void DistanceLoss::backward(const Tensor& prediction, const Tensor& target, const Tensor* mask, double weight,
                            Tensor& dPrediction, GradientMode mode) {
  const MaskLayout m = distanceMask(kind_, prediction, target, mask);
  requireShape(distanceName(kind_), "gradient", dPrediction.shape(), prediction.shape());
  const size_t n = prediction.count();
  setArgs(backward_, prediction.buffer(), target.buffer(), mask ? mask->buffer() : prediction.buffer(), mask ? 1 : 0,
          m.maskChannels, m.channels, m.plane, asInt(n), kind_ == Distance::L1 ? 1 : 0, static_cast<float>(weight / n),
          accumulates(mode), dPrediction.buffer());
  runBackward(n);
}

// ---- UvGradientLoss and UvSmoothness (spatial) share nn_spatial_* ---------------------------

namespace {
constexpr unsigned kSpatialArgs = 9;  // what setSpatialArgs sets; the terms buffer or the scale next

// Arguments 0..8 of nn_spatial_terms / nn_spatial_backward: u, target, hasTarget, mask, hasMask,
// channels, h, w, n.
void setSpatialArgs(cl::Kernel& k, const Tensor& u, const Tensor* target, const Tensor* mask) {
  const std::vector<int64_t>& s = u.shape();
  setArgs(k, u.buffer(), target ? target->buffer() : u.buffer(), target ? 1 : 0, mask ? mask->buffer() : u.buffer(),
          mask ? 1 : 0, static_cast<int>(s[1]), static_cast<int>(s[2]), static_cast<int>(s[3]), asInt(u.count()));
}

// A backward kernel's last arguments from `first` on: scale, accumulate, gradient.
void setGradientArgs(cl::Kernel& k, unsigned first, float scale, GradientMode mode, Tensor& gradient) {
  k.setArg(first, scale);
  k.setArg(first + 1, accumulates(mode));
  k.setArg(first + 2, gradient.buffer());
}

void checkUvGradient(const Tensor& prediction, const Tensor& target) {
  requireImage("uv gradient", "prediction", prediction);
  requireShape("uv gradient", "target", target.shape(), prediction.shape());
}
}  // namespace

UvGradientLoss::UvGradientLoss(TensorPool& pool) : LossKernels(pool, "nn_spatial_terms", "nn_spatial_backward") {}

Tensor UvGradientLoss::forward(const Tensor& prediction, const Tensor& target) {
  checkUvGradient(prediction, target);
  setSpatialArgs(terms_, prediction, &target, nullptr);
  return sumTerms(kSpatialArgs, prediction.count(), 1.0 / prediction.count());
}

void UvGradientLoss::backward(const Tensor& prediction, const Tensor& target, double weight, Tensor& dPrediction,
                              GradientMode mode) {
  checkUvGradient(prediction, target);
  requireShape("uv gradient", "gradient", dPrediction.shape(), prediction.shape());
  setSpatialArgs(backward_, prediction, &target, nullptr);
  setGradientArgs(backward_, kSpatialArgs, static_cast<float>(weight / prediction.count()), mode, dPrediction);
  runBackward(prediction.count());
}

// ---- UvSmoothness ---------------------------------------------------------------------------

namespace {
const char* termsKernelOf(Smoothness kind) {
  return kind == Smoothness::Spatial ? "nn_spatial_terms" : "nn_temporal_terms";
}
const char* backwardKernelOf(Smoothness kind) {
  return kind == Smoothness::Spatial ? "nn_spatial_backward" : "nn_temporal_backward";
}
}  // namespace

UvSmoothness::UvSmoothness(TensorPool& pool, Smoothness kind, int frames)
    : LossKernels(pool, termsKernelOf(kind), backwardKernelOf(kind)), kind_(kind), frames_(frames) {
  if (frames < orderOf(kind) + 1)
    throw Error("uv smoothness: " + std::to_string(frames) + " frames are too few for a difference of order " +
                std::to_string(orderOf(kind)));
}

int64_t UvSmoothness::frameElements(const Tensor& uv, const Tensor* mask) const {
  requireImage("uv smoothness", "uv", uv);
  if (uv.shape()[0] % frames_ != 0)
    throw Error("uv smoothness: a batch of " + std::to_string(uv.shape()[0]) + " is not " + std::to_string(frames_) +
                " frames of equal batches");
  if (mask) requireShape("uv smoothness", "mask", mask->shape(), withChannels(uv.shape(), 1));
  return static_cast<int64_t>(uv.count()) / frames_;
}

// Arguments 0..7 of nn_temporal_terms / nn_temporal_backward.
void UvSmoothness::setTemporalArgs(cl::Kernel& k, const Tensor& uv, const Tensor* mask, int64_t e) const {
  setArgs(k, uv.buffer(), mask ? mask->buffer() : uv.buffer(), mask ? 1 : 0, static_cast<int>(uv.shape()[1]),
          static_cast<int>(planeOf(uv.shape())), static_cast<int>(e), frames_, orderOf(kind_));
}

Tensor UvSmoothness::forward(const Tensor& uv, const Tensor* mask) {
  const int64_t e = frameElements(uv, mask);
  if (kind_ == Smoothness::Spatial) {
    setSpatialArgs(terms_, uv, nullptr, mask);
    return sumTerms(kSpatialArgs, uv.count(), 1.0 / e);
  }
  setTemporalArgs(terms_, uv, mask, e);
  return sumTerms(kTemporalArgs, static_cast<size_t>((frames_ - orderOf(kind_)) * e), 1.0 / e);
}

void UvSmoothness::backward(const Tensor& uv, const Tensor* mask, double weight, Tensor& dUv, GradientMode mode) {
  const int64_t e = frameElements(uv, mask);
  requireShape("uv smoothness", "gradient", dUv.shape(), uv.shape());
  const float scale = static_cast<float>(weight / e);
  if (kind_ == Smoothness::Spatial) {
    setSpatialArgs(backward_, uv, nullptr, mask);
    setGradientArgs(backward_, kSpatialArgs, scale, mode, dUv);
  } else {
    setTemporalArgs(backward_, uv, mask, e);
    setGradientArgs(backward_, kTemporalArgs, scale, mode, dUv);
  }
  runBackward(uv.count());
}

// ---- SmoothnessMask -------------------------------------------------------------------------

SmoothnessMask::SmoothnessMask(Device& device) : device_(device) {
  argmax_ = lossKernel(device, "nn_part_argmax");
  mask_ = lossKernel(device, "nn_smooth_mask");
}

void SmoothnessMask::partsFromLogits(const Tensor& logits, Tensor& parts) {
  checkClassLogits("smoothness mask", logits, "parts", parts);
  setArgs(argmax_, logits.buffer(), asInt(parts.count()), static_cast<int>(planeOf(logits.shape())), parts.buffer());
  launch(device_.queue(), argmax_, parts.count(), kLocal);
}

void SmoothnessMask::fromParts(const Tensor& parts, Tensor& mask) {
  requireImage("smoothness mask", "parts", parts);
  requireShape("smoothness mask", "parts", parts.shape(), withChannels(parts.shape(), 1));
  requireShape("smoothness mask", "mask", mask.shape(), parts.shape());
  const std::vector<int64_t>& s = parts.shape();
  setArgs(mask_, parts.buffer(), static_cast<int>(s[2]), static_cast<int>(s[3]), asInt(parts.count()), mask.buffer());
  launch(device_.queue(), mask_, parts.count(), kLocal);
}

}  // namespace tuv
