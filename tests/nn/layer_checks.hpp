#pragma once
// Shared by the structural layers' tests (tests/nn/test_*.cpp): random inputs, the relative
// error measure, and central finite differences of a scalar loss.
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

namespace tuv::test {

inline std::vector<float> randomFloats(size_t n, uint32_t seed, float lo = -1.0f, float hi = 1.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> v(n);
  for (float& x : v) x = u(rng);
  return v;
}

inline std::vector<double> toDouble(const std::vector<float>& v) { return {v.begin(), v.end()}; }

// The worst |a - ref| / max(floor, |ref|) over all values: relative, with a floor where the
// reference nears 0 (there the float device can only be close in absolute terms). The floor is
// 1e-3 for values of order 1; for values of any scale, 1e-3 of the largest (scaledFloor).
template <class T>
double worstRelative(const std::vector<T>& a, const std::vector<double>& ref, double floor = 1e-3) {
  if (a.size() != ref.size()) return INFINITY;
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i)
    worst = std::max(worst, std::abs(double(a[i]) - ref[i]) / std::max(floor, std::abs(ref[i])));
  return worst;
}
inline double scaledFloor(const std::vector<double>& ref) {
  double largest = 0;
  for (double r : ref) largest = std::max(largest, std::abs(r));
  return 1e-3 * largest;
}

// The largest |a - ref| over the largest |ref|: the measure for sums of many terms (batch
// statistics, dot products), whose values near 0 carry rounding errors the size of the terms,
// i.e. of the tensor's scale, not of the value itself.
template <class T>
double worstNormRelative(const std::vector<T>& a, const std::vector<double>& ref) {
  if (a.size() != ref.size()) return INFINITY;
  double error = 0, scale = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    error = std::max(error, std::abs(double(a[i]) - ref[i]));
    scale = std::max(scale, std::abs(ref[i]));
  }
  return scale > 0 ? error / scale : error;
}

// Measured errors by name, each checked against `limit` (shown with -s; a failure names it).
using NamedErrors = std::vector<std::pair<std::string, double>>;
inline void checkErrors(const NamedErrors& errors, double limit) {
  for (const auto& [what, error] : errors) {
    INFO(what << ": " << error);
    CHECK(error <= limit);
  }
}

inline double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

// d loss / d x by central differences, step h, every component of x in turn.
inline std::vector<double> numericGradient(const std::function<double(const std::vector<double>&)>& loss,
                                           std::vector<double> x, double h = 1e-5) {
  std::vector<double> g(x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    const double keep = x[i];
    x[i] = keep + h;
    const double up = loss(x);
    x[i] = keep - h;
    const double down = loss(x);
    x[i] = keep;
    g[i] = (up - down) / (2 * h);
  }
  return g;
}

// A network's gradient along one random direction: the device's (gradient . direction) and the
// central difference of `loss` (a double reference) at point +- step * direction. Checks the
// whole backward at once where a per-value check would take a forward per weight.
struct Directional {
  double analytic = 0, numeric = 0;
};
using Tensors = std::vector<std::vector<double>>;
inline Directional directionalCheck(const std::function<double(const Tensors&)>& loss, const Tensors& point,
                                    const Tensors& gradient, uint32_t seed, double step = 1e-6) {
  Tensors direction, up = point, down = point;
  Directional d;
  for (size_t i = 0; i < point.size(); ++i) {
    direction.push_back(toDouble(randomFloats(point[i].size(), seed + uint32_t(i))));
    d.analytic += dot(gradient[i], direction[i]);
    for (size_t k = 0; k < point[i].size(); ++k) {
      up[i][k] += step * direction[i][k];
      down[i][k] -= step * direction[i][k];
    }
  }
  d.numeric = (loss(up) - loss(down)) / (2 * step);
  return d;
}

}  // namespace tuv::test
