#include "host/nn/init.hpp"

#include <cmath>

#include "host/core/errors.hpp"

namespace tuv {

namespace {
HostTensor sized(const std::vector<int64_t>& shape, int64_t fanIn) {
  if (fanIn <= 0) throw Error("init: fan-in must be positive");
  HostTensor t{shape, {}};
  t.data.resize(t.count());
  return t;
}
}  // namespace

HostTensor heNormal(const std::vector<int64_t>& shape, int64_t fanIn, double slope, uint64_t seed) {
  HostTensor t = sized(shape, fanIn);
  const double sigma = std::sqrt(2.0 / (1 + slope * slope) / fanIn);
  SplitMix64 rng{seed};
  constexpr double kTwoPi = 6.283185307179586476925;
  for (size_t i = 0; i < t.data.size(); i += 2) {
    const double r = std::sqrt(-2 * std::log(1 - rng.uniform())), a = kTwoPi * rng.uniform();
    t.data[i] = static_cast<float>(sigma * r * std::cos(a));
    if (i + 1 < t.data.size()) t.data[i + 1] = static_cast<float>(sigma * r * std::sin(a));
  }
  return t;
}

HostTensor xavierUniform(const std::vector<int64_t>& shape, int64_t fanIn, int64_t fanOut, uint64_t seed) {
  HostTensor t = sized(shape, fanIn + fanOut);
  const double a = std::sqrt(6.0 / double(fanIn + fanOut));
  SplitMix64 rng{seed};
  for (float& x : t.data) x = static_cast<float>(a * (2 * rng.uniform() - 1));
  return t;
}

}  // namespace tuv
