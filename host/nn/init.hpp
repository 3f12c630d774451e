#pragma once
// Seeded weight initialisation for the network engine: He (Kaiming) normal for layers
// followed by a (leaky) ReLU, Xavier (Glorot) uniform otherwise. The generator is written out
// (splitmix64 and Box-Muller) rather than std::normal_distribution, whose values differ between
// standard libraries: the same seed gives the same bits everywhere.
#include <cstdint>
#include <vector>

#include "host/nn/checkpoint.hpp"

namespace tuv {

// splitmix64: a small generator whose sequence is fixed by its definition, so a seed gives the
// same values everywhere (initialisation, augmentation draws).
struct SplitMix64 {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return (next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1), 53 bits
  // numpy's randint(0, n): uniform in 0..n-1; 0 where n <= 0 (numpy refuses; the one choice).
  int below(int n) { return n > 0 ? static_cast<int>(uniform() * n) : 0; }
};

// N(0, gain^2 / fanIn), gain = sqrt(2 / (1 + slope^2)) (slope: LeakyReLU's, 0 for ReLU).
HostTensor heNormal(const std::vector<int64_t>& shape, int64_t fanIn, double slope, uint64_t seed);
// U(-a, a), a = sqrt(6 / (fanIn + fanOut)).
HostTensor xavierUniform(const std::vector<int64_t>& shape, int64_t fanIn, int64_t fanOut, uint64_t seed);

}  // namespace tuv
