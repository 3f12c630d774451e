#pragma once
// Seeded weight initialisation for the network engine (issue 13): He (Kaiming) normal for layers
// followed by a (leaky) ReLU, Xavier (Glorot) uniform otherwise. The generator is written out
// (splitmix64 and Box-Muller) rather than std::normal_distribution, whose values differ between
// standard libraries: the same seed gives the same bits everywhere.
#include <cstdint>
#include <vector>

#include "host/nn/checkpoint.hpp"

namespace tuv {

// N(0, gain^2 / fanIn), gain = sqrt(2 / (1 + slope^2)) (slope: LeakyReLU's, 0 for ReLU).
HostTensor heNormal(const std::vector<int64_t>& shape, int64_t fanIn, double slope, uint64_t seed);
// U(-a, a), a = sqrt(6 / (fanIn + fanOut)).
HostTensor xavierUniform(const std::vector<int64_t>& shape, int64_t fanIn, int64_t fanOut, uint64_t seed);

}  // namespace tuv
