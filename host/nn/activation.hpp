#pragma once
// Element-wise activations of the network engine, forward and backward on the device
// (kernels/nn_activation.cl), with their C++ reference in double.
#include <vector>

#include "host/nn/tensor.hpp"

namespace tuv {

enum class Activation { ReLU = 0, LeakyReLU = 1, Tanh = 2, Sigmoid = 3 };

class ActivationLayer {
 public:
  // `slope`: LeakyReLU's for x < 0 (the paper's 0.2); ignored by the others.
  ActivationLayer(Device& device, Activation kind, double slope = 0.2);
  // y = f(x); y must have x's shape.
  void forward(const Tensor& x, Tensor& y);
  // dx = dy * f'(x), from the forward's input.
  void backward(const Tensor& x, const Tensor& dy, Tensor& dx);

 private:
  Device& device_;
  Activation kind_;
  float slope_;
  cl::Kernel forward_, backward_;
};

// The reference: f(x) and f'(x) in double.
double activationReference(Activation kind, double slope, double x);
double activationDerivativeReference(Activation kind, double slope, double x);

}  // namespace tuv
