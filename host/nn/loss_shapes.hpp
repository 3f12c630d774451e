#pragma once
// Shape helpers the loss kernels' host side (loss.cpp) and their references (loss_reference.cpp)
// share; not part of the engine's interface.
#include <cstdint>
#include <vector>

#include "host/nn/loss.hpp"

namespace tuv::loss_shapes {

// `shape` (N x C x H x W) with C replaced.
inline std::vector<int64_t> withChannels(const std::vector<int64_t>& shape, int64_t channels) {
  return {shape[0], channels, shape[2], shape[3]};
}

inline int64_t planeOf(const std::vector<int64_t>& shape) { return shape[2] * shape[3]; }
inline int orderOf(Smoothness kind) { return static_cast<int>(kind); }  // Spatial 0, Temporal 1, SecondOrder 2

}  // namespace tuv::loss_shapes
