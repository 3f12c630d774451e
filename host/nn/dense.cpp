#include "host/nn/dense.hpp"

#include "host/nn/init.hpp"

namespace tuv {

Dense::Dense(TensorPool& pool, int inFeatures, int outFeatures, DenseMode mode)
    : device_(pool.device()), in_(inFeatures), out_(outFeatures), mode_(mode) {
  if (inFeatures <= 0 || outFeatures <= 0)
    throw Error("dense: features must be positive, not " + std::to_string(inFeatures) + " -> " +
                std::to_string(outFeatures));
  weight = Tensor(pool, {outFeatures, inFeatures});
  dWeight = Tensor(pool, {outFeatures, inFeatures});
  bias = Tensor(pool, {outFeatures});
  dBias = Tensor(pool, {outFeatures});
  forward_ = device_.kernel("nn_dense.cl", "nn_dense_forward");
  inputGrad_ = device_.kernel("nn_dense.cl", "nn_dense_input_grad");
  weightGrad_ = device_.kernel("nn_dense.cl", "nn_dense_weight_grad");
  biasGrad_ = device_.kernel("nn_dense.cl", "nn_dense_bias_grad");
}

void Dense::initialise(uint64_t seed) {
  weight.upload(xavierUniform(weight.shape(), in_, out_, seed).data);
  bias.upload(std::vector<float>(out_, 0.0f));
}

Dense::View Dense::viewOf(const Tensor& x) const {
  const Nchw s = nchwOf(x, "dense", "input");
  const View v = mode_ == DenseMode::Flatten ? View{s.n, s.c * s.plane(), 1} : View{s.n, s.c, s.plane()};
  if (v.features != in_)
    throw Error("dense: input of shape " + shapeText(x.shape()) + " gives " + std::to_string(v.features) +
                " features, the layer takes " + std::to_string(in_));
  if (int64_t(v.n) * out_ * v.positions >= INT_MAX) throw Error("dense: an output with too many values");
  return v;
}

std::vector<int64_t> Dense::outputShape(const Tensor& x) const {
  viewOf(x);
  const std::vector<int64_t>& s = x.shape();
  if (mode_ == DenseMode::Flatten) return {s[0], out_, 1, 1};
  return {s[0], out_, s[2], s[3]};
}

void Dense::forward(const Tensor& x, Tensor& y) {
  const View v = viewOf(x);
  requireShape(y, outputShape(x), "dense", "output");
  if (y.count() == 0) return;
  setArgs(forward_, x.buffer(), weight.buffer(), bias.buffer(), v.n, v.features, out_, v.positions, y.buffer());
  launch(device_.queue(), forward_, y.count(), kLayerLocal);
}

void Dense::backward(const Tensor& x, const Tensor& dy, Tensor& dx, GradientMode mode) {
  const View v = viewOf(x);
  requireShape(dy, outputShape(x), "dense", "output gradient");
  requireShape(dx, x.shape(), "dense", "input gradient");
  const int accumulate = mode == GradientMode::Accumulate ? 1 : 0;
  cl::CommandQueue& q = device_.queue();
  if (x.count() > 0) {
    setArgs(inputGrad_, dy.buffer(), weight.buffer(), v.n, v.features, out_, v.positions, dx.buffer());
    launch(q, inputGrad_, x.count(), kLayerLocal);
  }
  setArgs(weightGrad_, x.buffer(), dy.buffer(), v.n, v.features, out_, v.positions, accumulate, dWeight.buffer());
  launch(q, weightGrad_, dWeight.count(), kLayerLocal);
  setArgs(biasGrad_, dy.buffer(), v.n, out_, v.positions, accumulate, dBias.buffer());
  launch(q, biasGrad_, out_, kLayerLocal);
}

std::vector<double> denseReference(const std::vector<double>& x, int64_t n, int64_t positions,
                                   const std::vector<double>& weight, const std::vector<double>& bias) {
  const int64_t outputs = bias.size(), features = weight.size() / outputs;
  if (x.size() != size_t(n * features * positions)) throw Error("denseReference: x does not fit the weights");
  std::vector<double> y(n * outputs * positions);
  for (int64_t b = 0; b < n; ++b)
    for (int64_t o = 0; o < outputs; ++o)
      for (int64_t p = 0; p < positions; ++p) {
        double s = bias[o];
        for (int64_t f = 0; f < features; ++f) s += weight[o * features + f] * x[(b * features + f) * positions + p];
        y[(b * outputs + o) * positions + p] = s;
      }
  return y;
}

DenseGradients denseBackwardReference(const std::vector<double>& x, int64_t n, int64_t positions,
                                      const std::vector<double>& weight, const std::vector<double>& dy) {
  const int64_t features = x.size() / (n * positions), outputs = weight.size() / features;
  if (dy.size() != size_t(n * outputs * positions)) throw Error("denseBackwardReference: dy does not fit");
  DenseGradients g{std::vector<double>(x.size(), 0.0), std::vector<double>(weight.size(), 0.0),
                   std::vector<double>(outputs, 0.0)};
  for (int64_t b = 0; b < n; ++b)
    for (int64_t o = 0; o < outputs; ++o)
      for (int64_t p = 0; p < positions; ++p) {
        const double d = dy[(b * outputs + o) * positions + p];
        g.dBias[o] += d;
        for (int64_t f = 0; f < features; ++f) {
          const size_t xi = (b * features + f) * positions + p;
          g.dWeight[o * features + f] += d * x[xi];
          g.dx[xi] += d * weight[o * features + f];
        }
      }
  return g;
}

}  // namespace tuv
