#pragma once
// Shape checks shared by the structural layers (elementwise, batchnorm, dense, channels,
// onehot): tensors read as N x C x H x W, sizes handed to the kernels as int, and refusals that
// name the layer, the tensor and both shapes.
#include <climits>
#include <string>
#include <vector>

#include "host/core/errors.hpp"
#include "host/nn/tensor.hpp"

namespace tuv {

// The work-group size of every structural layer's kernels (PoCL compiles once per size).
constexpr size_t kLayerLocal = 64;

inline std::string shapeText(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

struct Nchw {
  int n = 0, c = 0, h = 0, w = 0;
  int plane() const { return h * w; }
  int count() const { return n * c * h * w; }
};

// `t` as N x C x H x W: Error unless it is 4-D with fewer than INT_MAX values (the kernels index
// with int).
inline Nchw nchwOf(const Tensor& t, const char* layer, const char* what) {
  const std::vector<int64_t>& s = t.shape();
  if (s.size() != 4)
    throw Error(std::string(layer) + ": " + what + " of shape " + shapeText(s) + " is not N x C x H x W");
  if (t.count() >= static_cast<size_t>(INT_MAX))
    throw Error(std::string(layer) + ": " + what + " of shape " + shapeText(s) + " has too many values");
  return {static_cast<int>(s[0]), static_cast<int>(s[1]), static_cast<int>(s[2]), static_cast<int>(s[3])};
}

inline void requireShape(const Tensor& t, const std::vector<int64_t>& shape, const char* layer, const char* what) {
  if (t.shape() != shape)
    throw Error(std::string(layer) + ": " + what + " of shape " + shapeText(t.shape()) + ", expected " +
                shapeText(shape));
}

}  // namespace tuv
