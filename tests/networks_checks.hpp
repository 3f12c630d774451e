#pragma once
// Shared by the networks' tests (tests/test_generator.cpp, test_discriminator.cpp,
// test_phase_*.cpp): small shapes, and the generator's input from parts and U, V.
#include <vector>

#include "host/networks/discriminator.hpp"
#include "host/networks/generator.hpp"
#include "host/nn/channels.hpp"
#include "host/nn/onehot.hpp"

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

}  // namespace tuv::test
