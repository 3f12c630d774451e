#pragma once
// Fully connected layer of the network engine on the device (kernels/nn_dense.cl),
// with the C++ reference in double. x (N x C x H x W) is read as N x F x P and
//   y[n, o, p] = sum_f W[o, f] x[n, f, p] + b[o]       (W: O x F, b: O)
// Flatten: F = C H W, P = 1, y is N x O x 1 x 1 (the brief's head: F = 128 x 2 x 2, O = 1).
// PerPixel: F = C, P = H W, y is N x O x H x W, the same weights at every pixel: what the
// official discriminator's tf.layers.Dense does to its N x H x W x C input (tools/net.py,
// "channel-wise dense layer"), i.e. a 1 x 1 convolution.
// Backward: dx[n, f, p] = sum_o W[o, f] dy[n, o, p]; dW[o, f] = sum_{n, p} dy[n, o, p] x[n, f, p];
// db[o] = sum_{n, p} dy[n, o, p]; each value one work-item's loop in a fixed order.
#include <cstdint>
#include <vector>

#include "host/nn/layer_shapes.hpp"
#include "host/nn/tensor.hpp"

namespace tuv {

enum class DenseMode { Flatten, PerPixel };

class Dense {
 public:
  // weight O x F and bias O, contents undefined until initialise() or an upload.
  Dense(TensorPool& pool, int inFeatures, int outFeatures, DenseMode mode = DenseMode::Flatten);
  // Xavier uniform weights (fan-in F, fan-out O, as the official's xavier_initializer), bias 0.
  void initialise(uint64_t seed);

  // The output's shape for input x (Error when x does not fit the layer).
  std::vector<int64_t> outputShape(const Tensor& x) const;
  void forward(const Tensor& x, Tensor& y);
  // dx (x's shape) from dy; dWeight and dBias overwritten, or added to with Accumulate.
  void backward(const Tensor& x, const Tensor& dy, Tensor& dx, GradientMode mode = GradientMode::Overwrite);

  // For Adam, in this order: weight, bias; and their gradients.
  std::vector<Tensor*> parameters() { return {&weight, &bias}; }
  std::vector<Tensor*> gradients() { return {&dWeight, &dBias}; }

  Tensor weight, bias, dWeight, dBias;

 private:
  struct View {
    int n, features, positions;
  };
  View viewOf(const Tensor& x) const;

  Device& device_;
  int in_, out_;
  DenseMode mode_;
  cl::Kernel forward_, inputGrad_, weightGrad_, biasGrad_;
};

// The reference, in double: x as N x F x P (positions P = 1 for Flatten), w O x F, y N x O x P.
struct DenseGradients {
  std::vector<double> dx, dWeight, dBias;
};
std::vector<double> denseReference(const std::vector<double>& x, int64_t n, int64_t positions,
                                   const std::vector<double>& weight, const std::vector<double>& bias);
DenseGradients denseBackwardReference(const std::vector<double>& x, int64_t n, int64_t positions,
                                      const std::vector<double>& weight, const std::vector<double>& dy);

}  // namespace tuv
