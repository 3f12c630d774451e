#include "host/nn/elementwise.hpp"

#include <cmath>

#include "host/nn/layer_shapes.hpp"

namespace tuv {

namespace {
// The values of `a` as an int for the kernels; Error when `b` is of another shape.
int sameCount(const Tensor& a, const Tensor& b, const char* what) {
  requireShape(b, a.shape(), "elementwise", what);
  if (a.count() >= static_cast<size_t>(INT_MAX)) throw Error("elementwise: a tensor with too many values");
  return static_cast<int>(a.count());
}
}  // namespace

Elementwise::Elementwise(Device& device) : device_(device) {
  add_ = device.kernel("nn_elementwise.cl", "nn_add");
  multiply_ = device.kernel("nn_elementwise.cl", "nn_multiply");
  accumulate_ = device.kernel("nn_elementwise.cl", "nn_accumulate");
  scale_ = device.kernel("nn_elementwise.cl", "nn_scale");
  zeroBelow_ = device.kernel("nn_elementwise.cl", "nn_zero_below");
}

void Elementwise::binary(cl::Kernel& kernel, const Tensor& a, const Tensor& b, Tensor& y, const char* second,
                         const char* result) {
  const int n = sameCount(a, b, second);
  sameCount(a, y, result);
  if (n == 0) return;
  setArgs(kernel, a.buffer(), b.buffer(), n, y.buffer());
  launch(device_.queue(), kernel, n, kLayerLocal);
}

void Elementwise::add(const Tensor& a, const Tensor& b, Tensor& y) { binary(add_, a, b, y, "second term", "sum"); }

void Elementwise::multiply(const Tensor& a, const Tensor& b, Tensor& y) {
  binary(multiply_, a, b, y, "second factor", "product");
}

void Elementwise::accumulate(Tensor& dst, const Tensor& src, double factor) {
  const int n = sameCount(dst, src, "added tensor");
  if (n == 0) return;
  setArgs(accumulate_, dst.buffer(), src.buffer(), static_cast<float>(factor), n);
  launch(device_.queue(), accumulate_, n, kLayerLocal);
}

void Elementwise::scale(const Tensor& x, double factor, Tensor& y) {
  const int n = sameCount(x, y, "scaled output");
  if (n == 0) return;
  setArgs(scale_, x.buffer(), static_cast<float>(factor), n, y.buffer());
  launch(device_.queue(), scale_, n, kLayerLocal);
}

void Elementwise::zeroBelow(Tensor& x, double threshold) {
  const int n = sameCount(x, x, "tensor");
  if (n == 0) return;
  setArgs(zeroBelow_, x.buffer(), static_cast<float>(threshold), n);
  launch(device_.queue(), zeroBelow_, n, kLayerLocal);
}

std::vector<double> addReference(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) throw Error("addReference: terms of different sizes");
  std::vector<double> y(a.size());
  for (size_t i = 0; i < a.size(); ++i) y[i] = a[i] + b[i];
  return y;
}

std::vector<double> multiplyReference(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) throw Error("multiplyReference: factors of different sizes");
  std::vector<double> y(a.size());
  for (size_t i = 0; i < a.size(); ++i) y[i] = a[i] * b[i];
  return y;
}

void accumulateReference(std::vector<double>& dst, const std::vector<double>& src, double factor) {
  if (dst.size() != src.size()) throw Error("accumulateReference: tensors of different sizes");
  for (size_t i = 0; i < dst.size(); ++i) dst[i] += factor * src[i];
}

std::vector<double> scaleReference(const std::vector<double>& x, double factor) {
  std::vector<double> y(x.size());
  for (size_t i = 0; i < x.size(); ++i) y[i] = factor * x[i];
  return y;
}

void zeroBelowReference(std::vector<double>& x, double threshold) {
  for (double& v : x)
    if (std::abs(v) < threshold) v = 0;
}

}  // namespace tuv
