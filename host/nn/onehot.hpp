#pragma once
// One-hot encoding of the DensePose part index for the network engine, on the device
// (kernel nn_one_hot in kernels/nn_channels.cl), with its C++ reference. No gradient: the index
// is an input, never learned.
#include <vector>

#include "host/core/uvmap.hpp"
#include "host/nn/tensor.hpp"

namespace tuv {

// DensePose's I: 0 background, 1..24 body parts (kPartClasses classes).
class OneHot {
 public:
  explicit OneHot(Device& device, int classes = kPartClasses);
  // index N x 1 x H x W of integer-valued floats -> y N x classes x H x W, y[n, k, h, w] = 1 where
  // index[n, 0, h, w] == k, else 0. A value that is not one of 0..classes-1 (negative, too
  // large, not an integer, NaN) equals no k: its pixel gets all zeros.
  void forward(const Tensor& index, Tensor& y);

 private:
  Device& device_;
  int classes_;
  cl::Kernel oneHot_;
};

// The reference: index values of `n` images of `plane` pixels -> n x classes x plane.
std::vector<double> oneHotReference(const std::vector<float>& index, int n, int plane, int classes);

}  // namespace tuv
