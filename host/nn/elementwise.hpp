#pragma once
// Element-wise tensor arithmetic of the network engine on the device
// (kernels/nn_elementwise.cl), with the C++ reference in double: the residual add, the sum of
// gradients where branches meet, and scaling by a constant. Tensors of any shape, all the same.
//
// Backward of add: y = a + b gives dL/da = dL/db = dL/dy, so there is no backward kernel; the
// caller passes dy on to both branches (the same tensor, or accumulate() into each branch's
// gradient). Backward of scale: dx = s dy, i.e. scale() again.
#include <vector>

#include "host/nn/tensor.hpp"

namespace tuv {

class Elementwise {
 public:
  explicit Elementwise(Device& device);
  // y = a + b. y may be a or b.
  void add(const Tensor& a, const Tensor& b, Tensor& y);
  // y = a b, value by value (masks: their intersection). y may be a or b.
  void multiply(const Tensor& a, const Tensor& b, Tensor& y);
  // dst += factor * src (factor 1: the gradients of two branches summed).
  void accumulate(Tensor& dst, const Tensor& src, double factor = 1);
  // y = factor * x. y may be x.
  void scale(const Tensor& x, double factor, Tensor& y);
  // x = 0 where |x| < threshold (NaN kept).
  void zeroBelow(Tensor& x, double threshold);

 private:
  // y = kernel(a, b), value by value; `second`, `result` name b and y in a shape error.
  void binary(cl::Kernel& kernel, const Tensor& a, const Tensor& b, Tensor& y, const char* second, const char* result);
  Device& device_;
  cl::Kernel add_, multiply_, accumulate_, scale_, zeroBelow_;
};

// The reference, in double.
std::vector<double> addReference(const std::vector<double>& a, const std::vector<double>& b);
std::vector<double> multiplyReference(const std::vector<double>& a, const std::vector<double>& b);
void accumulateReference(std::vector<double>& dst, const std::vector<double>& src, double factor);
std::vector<double> scaleReference(const std::vector<double>& x, double factor);
void zeroBelowReference(std::vector<double>& x, double threshold);

}  // namespace tuv
