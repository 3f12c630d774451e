#pragma once
// Shared by the networks' tests (tests/networks/test_generator.cpp, test_discriminator.cpp,
// test_phase_*.cpp): small shapes, and the generator's input from parts and U, V.
#include <cmath>
#include <vector>

#include "host/networks/discriminator.hpp"
#include "host/networks/generator.hpp"
#include "host/nn/adam.hpp"
#include "host/nn/channels.hpp"
#include "host/nn/onehot.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

inline GeneratorShape smallGenerator(int channels, int blocks, int kernel = 3) {
  GeneratorShape s;
  s.channels = channels;
  s.blocks = blocks;
  s.kernel = kernel;
  return s;
}

inline DiscriminatorShape smallDiscriminator(int inputChannels, int channels = 8, int blocks = 2) {
  DiscriminatorShape s;
  s.inputChannels = inputChannels;
  s.channels = channels;
  s.blocks = blocks;
  return s;
}

// The generator's input, n x 27 x h x w: the one-hot of `parts` (n x h x w) and `uv` (n x 2 x h x w).
inline Tensor rawInput(TensorPool& pool, const std::vector<float>& parts, const std::vector<float>& uv, int n, int h,
                       int w) {
  Tensor index(pool, {n, 1, h, w}), planes(pool, {n, 2, h, w}), oneHot(pool, {n, 25, h, w}), input(pool, {n, 27, h, w});
  index.upload(parts);
  planes.upload(uv);
  OneHot(pool.device()).forward(index, oneHot);
  Channels(pool.device()).concat({&oneHot, &planes}, input);
  return input;
}

// Raw parts in firstPart..24 and U, V in 0..1 at random, `items` of size x size, from `seed`.
struct RawIuv {
  std::vector<float> parts, uv;  // items x size x size, items x 2 x size x size
};
inline RawIuv randomRawIuv(int items, int size, uint32_t seed, int firstPart) {
  const size_t pixels = size_t(items) * size * size;
  const std::vector<float> noise = randomFloats(pixels * 3, seed, 0, 1);
  RawIuv r{std::vector<float>(pixels), std::vector<float>(noise.begin() + pixels, noise.end())};
  for (size_t i = 0; i < pixels; ++i) r.parts[i] = firstPart + std::floor(noise[i] * (25 - firstPart));
  return r;
}

// A model's weights, per parameter tensor or all in one list, and its gradients in one list.
inline std::vector<std::vector<float>> weightsOf(Model& m) {
  std::vector<std::vector<float>> w;
  for (Tensor* p : m.parameters()) w.push_back(p->download());
  return w;
}
inline std::vector<float> flatOf(const std::vector<Tensor*>& tensors) {
  std::vector<float> all;
  for (Tensor* t : tensors)
    for (float v : t->download()) all.push_back(v);
  return all;
}
// The phases' Adam (1e-3: a few steps move the weights), and a 1-element loss's value.
inline AdamOptions testAdam() {
  AdamOptions o;
  o.rate = 1e-3;
  return o;
}
inline float valueOf(const Tensor& t) { return const_cast<Tensor&>(t).download()[0]; }

inline std::vector<float> flatWeights(Model& m) { return flatOf(m.parameters()); }
inline std::vector<float> flatGradients(Model& m) { return flatOf(m.gradients()); }

}  // namespace tuv::test
