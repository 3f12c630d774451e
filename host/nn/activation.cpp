#include "host/nn/activation.hpp"

#include <cmath>

#include "host/core/errors.hpp"

namespace tuv {

namespace {
constexpr size_t kLocal = 64;

void checkSameShape(const Tensor& a, const Tensor& b, const char* what) {
  if (a.shape() != b.shape()) throw Error(std::string("activation: ") + what + " of another shape");
}
}  // namespace

ActivationLayer::ActivationLayer(Device& device, Activation kind, double slope)
    : device_(device), kind_(kind), slope_(static_cast<float>(slope)) {
  forward_ = device.kernel("nn_activation.cl", "nn_activation_forward");
  backward_ = device.kernel("nn_activation.cl", "nn_activation_backward");
}

void ActivationLayer::forward(const Tensor& x, Tensor& y) {
  checkSameShape(x, y, "output");
  if (x.count() == 0) return;
  const int n = static_cast<int>(x.count());
  setArgs(forward_, x.buffer(), n, static_cast<int>(kind_), slope_, y.buffer());
  launch(device_.queue(), forward_, x.count(), kLocal);
}

void ActivationLayer::backward(const Tensor& x, const Tensor& dy, Tensor& dx) {
  checkSameShape(x, dy, "gradient");
  checkSameShape(x, dx, "input gradient");
  if (x.count() == 0) return;
  const int n = static_cast<int>(x.count());
  setArgs(backward_, x.buffer(), dy.buffer(), n, static_cast<int>(kind_), slope_, dx.buffer());
  launch(device_.queue(), backward_, x.count(), kLocal);
}

double activationReference(Activation kind, double slope, double x) {
  switch (kind) {
    case Activation::ReLU:
      return std::max(x, 0.0);
    case Activation::LeakyReLU:
      return x > 0 ? x : slope * x;
    case Activation::Tanh:
      return std::tanh(x);
    default:
      return 1 / (1 + std::exp(-x));
  }
}

double activationDerivativeReference(Activation kind, double slope, double x) {
  switch (kind) {
    case Activation::ReLU:
      return x > 0 ? 1 : 0;
    case Activation::LeakyReLU:
      return x > 0 ? 1 : slope;
    case Activation::Tanh:
      return 1 - std::tanh(x) * std::tanh(x);
    default: {
      const double s = 1 / (1 + std::exp(-x));
      return s * (1 - s);
    }
  }
}

}  // namespace tuv
