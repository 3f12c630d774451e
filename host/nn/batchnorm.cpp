#include "host/nn/batchnorm.hpp"

#include <cmath>

namespace tuv {

namespace {
constexpr int kChunk = 256;  // values per work-item of the per-channel sums; BN_CHUNK

std::string batchNormOptions() { return buildOptions({{"BN_CHUNK", kChunk}}); }

Tensor filled(TensorPool& pool, int channels, float value) {
  Tensor t(pool, {channels});
  t.upload(std::vector<float>(channels, value));
  return t;
}

// Reference helpers: channel c of value i in an N x C x H x W tensor, and M = N H W.
struct RefLayout {
  int64_t channels, plane, count;
  explicit RefLayout(const std::vector<int64_t>& s) {
    if (s.size() != 4) throw Error("batchnorm reference: x is not N x C x H x W");
    channels = s[1];
    plane = s[2] * s[3];
    count = s[0] * plane;
  }
  int64_t channelOf(size_t i) const { return static_cast<int64_t>(i) / plane % channels; }
};
}  // namespace

BatchNorm2d::BatchNorm2d(TensorPool& pool, int channels, const BatchNormOptions& options)
    : pool_(pool), options_(options), channels_(channels) {
  if (channels <= 0) throw Error("batchnorm: channels must be positive, not " + std::to_string(channels));
  if (!(options.epsilon > 0)) throw Error("batchnorm: epsilon must be positive");
  if (!(options.decay >= 0 && options.decay <= 1)) throw Error("batchnorm: decay must lie in [0, 1]");
  gamma = filled(pool, channels, 1.0f);
  beta = filled(pool, channels, 0.0f);
  dGamma = filled(pool, channels, 0.0f);
  dBeta = filled(pool, channels, 0.0f);
  runningMean = filled(pool, channels, 0.0f);
  runningVar = filled(pool, channels, 1.0f);
  mean_ = Tensor(pool, {channels});
  invStd_ = Tensor(pool, {channels});
  sums_ = Tensor(pool, {channels, 2});
  Device& d = pool.device();
  const std::string o = batchNormOptions();
  partialStats_ = d.kernel("nn_batchnorm.cl", "nn_bn_partial_stats", o);
  finishStats_ = d.kernel("nn_batchnorm.cl", "nn_bn_finish_stats", o);
  evalStats_ = d.kernel("nn_batchnorm.cl", "nn_bn_eval_stats", o);
  normalize_ = d.kernel("nn_batchnorm.cl", "nn_bn_normalize", o);
  partialGrads_ = d.kernel("nn_batchnorm.cl", "nn_bn_partial_grads", o);
  finishGrads_ = d.kernel("nn_batchnorm.cl", "nn_bn_finish_grads", o);
  inputGrad_ = d.kernel("nn_batchnorm.cl", "nn_bn_input_grad", o);
}

std::vector<Tensor*> BatchNorm2d::parameters() {
  if (options_.learnScale) return {&gamma, &beta};
  return {&beta};
}

std::vector<Tensor*> BatchNorm2d::gradients() {
  if (options_.learnScale) return {&dGamma, &dBeta};
  return {&dBeta};
}

Nchw BatchNorm2d::checkInput(const Tensor& x, const Tensor& other, const char* what) const {
  const Nchw s = nchwOf(x, "batchnorm", "input");
  if (s.c != channels_)
    throw Error("batchnorm: input of shape " + shapeText(x.shape()) + " for a layer of " + std::to_string(channels_) +
                " channels");
  requireShape(other, x.shape(), "batchnorm", what);
  return s;
}

int BatchNorm2d::chunksOf(const Nchw& s) const { return (s.n * s.plane() + kChunk - 1) / kChunk; }

void BatchNorm2d::ensurePartial(const Nchw& s) {
  const int64_t values = 2 * int64_t(channels_) * chunksOf(s);
  if (partial_.count() != static_cast<size_t>(values)) partial_ = Tensor(pool_, {values});
}

void BatchNorm2d::statistics(const Tensor& x, const Nchw& s, bool update) {
  cl::CommandQueue& q = pool_.device().queue();
  const float epsilon = static_cast<float>(options_.epsilon);
  if (!training) {
    setArgs(evalStats_, runningMean.buffer(), runningVar.buffer(), channels_, epsilon, mean_.buffer(),
            invStd_.buffer());
    launch(q, evalStats_, channels_, kLayerLocal);
    return;
  }
  ensurePartial(s);
  const int count = s.n * s.plane(), chunks = chunksOf(s);
  setArgs(partialStats_, x.buffer(), channels_, s.plane(), count, chunks, partial_.buffer());
  launch(q, partialStats_, size_t(channels_) * chunks, kLayerLocal);
  setArgs(finishStats_, partial_.buffer(), channels_, count, chunks, epsilon, update ? 1 : 0,
          static_cast<float>(options_.decay), mean_.buffer(), invStd_.buffer(), runningMean.buffer(),
          runningVar.buffer());
  launch(q, finishStats_, channels_, kLayerLocal);
}

void BatchNorm2d::forward(const Tensor& x, Tensor& y) {
  const Nchw s = checkInput(x, y, "output");
  if (s.count() == 0) throw Error("batchnorm: an empty batch has no statistics");
  statistics(x, s, true);
  setArgs(normalize_, x.buffer(), mean_.buffer(), invStd_.buffer(), gamma.buffer(), beta.buffer(), channels_, s.plane(),
          s.count(), y.buffer());
  launch(pool_.device().queue(), normalize_, s.count(), kLayerLocal);
}

void BatchNorm2d::backward(const Tensor& x, const Tensor& dy, Tensor& dx, GradientMode mode) {
  const Nchw s = checkInput(x, dy, "output gradient");
  requireShape(dx, x.shape(), "batchnorm", "input gradient");
  if (s.count() == 0) throw Error("batchnorm: an empty batch has no statistics");
  statistics(x, s, false);
  ensurePartial(s);
  cl::CommandQueue& q = pool_.device().queue();
  const int count = s.n * s.plane(), chunks = chunksOf(s);
  setArgs(partialGrads_, x.buffer(), dy.buffer(), mean_.buffer(), channels_, s.plane(), count, chunks,
          partial_.buffer());
  launch(q, partialGrads_, size_t(channels_) * chunks, kLayerLocal);
  setArgs(finishGrads_, partial_.buffer(), invStd_.buffer(), channels_, chunks,
          mode == GradientMode::Accumulate ? 1 : 0, sums_.buffer(), dGamma.buffer(), dBeta.buffer());
  launch(q, finishGrads_, channels_, kLayerLocal);
  setArgs(inputGrad_, x.buffer(), dy.buffer(), mean_.buffer(), invStd_.buffer(), gamma.buffer(), sums_.buffer(),
          channels_, s.plane(), count, training ? 1 : 0, s.count(), dx.buffer());
  launch(q, inputGrad_, s.count(), kLayerLocal);
}

BatchNormStatistics batchStatisticsReference(const std::vector<double>& x, const std::vector<int64_t>& shape) {
  const RefLayout l(shape);
  BatchNormStatistics s{std::vector<double>(l.channels, 0.0), std::vector<double>(l.channels, 0.0)};
  for (size_t i = 0; i < x.size(); ++i) s.mean[l.channelOf(i)] += x[i] / l.count;
  for (size_t i = 0; i < x.size(); ++i) {
    const double d = x[i] - s.mean[l.channelOf(i)];
    s.var[l.channelOf(i)] += d * d / l.count;
  }
  return s;
}

std::vector<double> batchNormReference(const std::vector<double>& x, const std::vector<int64_t>& shape,
                                       const std::vector<double>& gamma, const std::vector<double>& beta,
                                       const BatchNormStatistics& stats, double epsilon) {
  const RefLayout l(shape);
  std::vector<double> y(x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    const int64_t c = l.channelOf(i);
    y[i] = gamma[c] * (x[i] - stats.mean[c]) / std::sqrt(stats.var[c] + epsilon) + beta[c];
  }
  return y;
}

void runningUpdateReference(BatchNormStatistics& running, const BatchNormStatistics& batch, int64_t count,
                            double decay) {
  const double bessel = count > 1 ? double(count) / (count - 1) : 1.0;
  for (size_t c = 0; c < running.mean.size(); ++c) {
    running.mean[c] = decay * running.mean[c] + (1 - decay) * batch.mean[c];
    running.var[c] = decay * running.var[c] + (1 - decay) * batch.var[c] * bessel;
  }
}

BatchNormGradients batchNormBackwardReference(const std::vector<double>& x, const std::vector<int64_t>& shape,
                                              const std::vector<double>& gamma, const std::vector<double>& dy,
                                              bool training, const BatchNormStatistics& running, double epsilon) {
  const RefLayout l(shape);
  const BatchNormStatistics s = training ? batchStatisticsReference(x, shape) : running;
  BatchNormGradients g{std::vector<double>(x.size()), std::vector<double>(l.channels, 0.0),
                       std::vector<double>(l.channels, 0.0)};
  std::vector<double> invStd(l.channels), xhat(x.size());
  for (int64_t c = 0; c < l.channels; ++c) invStd[c] = 1 / std::sqrt(s.var[c] + epsilon);
  for (size_t i = 0; i < x.size(); ++i) {
    const int64_t c = l.channelOf(i);
    xhat[i] = (x[i] - s.mean[c]) * invStd[c];
    g.dBeta[c] += dy[i];
    g.dGamma[c] += dy[i] * xhat[i];
  }
  for (size_t i = 0; i < x.size(); ++i) {
    const int64_t c = l.channelOf(i);
    const double through = training ? (g.dBeta[c] + xhat[i] * g.dGamma[c]) / l.count : 0.0;
    g.dx[i] = gamma[c] * invStd[c] * (dy[i] - through);
  }
  return g;
}

}  // namespace tuv
