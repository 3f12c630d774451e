#pragma once
// The convolutions the nn tests run (tests/nn/test_ops.cpp, test_conv2d.cpp): kernel sizes,
// strides, padding, no bias, and the row widths of the kernels' fast paths.
#include "host/nn/conv2d.hpp"

namespace tuv::test {

struct ConvCase {
  const char* name;
  Conv2dShape shape;
  int n, h, w;
};
inline const ConvCase kConvCases[] = {
    {"3x3 same", {3, 5, 3, 1, 1, true}, 2, 7, 6},
    {"4x4 stride 2 (the discriminators')", {4, 6, 4, 2, 1, true}, 3, 8, 8},
    {"7x7 same (the generator's)", {2, 9, 7, 1, 3, true}, 2, 9, 10},
    {"1x1 without bias", {5, 3, 1, 1, 0, false}, 2, 4, 5},
    {"5x5 stride 3, no padding", {2, 4, 5, 3, 0, true}, 1, 11, 12},
    // Output rows of 33: whole vectors of 16 pixels and a scalar tail (the column kernels' fast path).
    {"3x3 same, rows wider than a vector", {3, 4, 3, 1, 1, true}, 2, 5, 33},
    // Output rows of whole vectors: the implicit GEMM (the forward; for 3x3 same dx too).
    {"5x5 padding 1, output rows of 16", {2, 3, 5, 1, 1, true}, 1, 6, 18},
    {"3x3 same, rows of 32", {3, 5, 3, 1, 1, true}, 2, 4, 32},
    // 3200 pixels: dW's depth in three slices (kMinSliceDepth 1024).
    {"3x3 same, dW in depth slices", {2, 3, 3, 1, 1, true}, 2, 40, 40},
};

}  // namespace tuv::test
