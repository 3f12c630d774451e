#pragma once
// The U, V base of a generator with temporal context (`tuv train --uv-base mean`) on the
// device (kernels/nn_context_mean.cl), with the C++ reference in double: each pixel's U, V
// averaged over the frames of the input whose part there is frame t's, the trivial baseline of
// `tuv smooth` (host/metrics/temporal_mean.hpp) on G's input. G adds its residual to this rather
// than to frame t's U, V, so that it starts as steady as that baseline.
//
// Input N x frames (parts + 2) x H x W, each frame's one-hot parts then U, V, frame t first
// (GeneratorShape's layout); base N x 2 x H x W. A pixel's part is its largest part channel;
// a background pixel (part 0) keeps frame t's U, V.
#include <vector>

#include "host/nn/tensor.hpp"

namespace tuv {

class ContextMean {
 public:
  ContextMean(Device& device, int frames, int parts);
  void forward(const Tensor& in, Tensor& base);
  // dIn's U, V channels += the gradient of base . dBase (the parts get none: they choose, they
  // are not averaged).
  void backwardAccumulate(const Tensor& in, const Tensor& dBase, Tensor& dIn);

 private:
  void check(const Tensor& in, const Tensor& base) const;

  Device& device_;
  int frames_, parts_;
  cl::Kernel forward_, backward_;
};

// The reference, in double: x as ContextMean's input, n images of `plane` values.
std::vector<double> contextMeanReference(const std::vector<double>& x, int n, int plane, int frames, int parts);

}  // namespace tuv
