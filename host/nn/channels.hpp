#pragma once
// Channel concatenation and split of the network engine on the device
// (kernels/nn_channels.cl), with the C++ reference in double. All tensors N x C x H x W with
// the same N, H and W; the pieces' channels, in order, make up the whole's.
//   concat: the generator's input (25 one-hot channels, U, V), a discriminator's triplets
//   split:  the generator's output (25 I logits, 2 UV channels)
// Each is the other's backward: concat's dy is split into the pieces' gradients, split's
// pieces' gradients are concatenated into dx. Copies only: the values come through bit for bit.
#include <vector>

#include "host/nn/tensor.hpp"

namespace tuv {

class Channels {
 public:
  explicit Channels(Device& device);
  // whole = the pieces side by side along C.
  void concat(const std::vector<const Tensor*>& pieces, Tensor& whole);
  // Each piece from its channels of `whole`, in order.
  void split(const Tensor& whole, const std::vector<Tensor*>& pieces);

 private:
  // Copies channels [from, from + channels) of src into [to, to + channels) of dst.
  void copy(const Tensor& src, int from, Tensor& dst, int to, int channels);
  // Error unless every piece matches whole in N, H, W and their channels add up to whole's.
  void check(const Tensor& whole, const std::vector<const Tensor*>& pieces) const;

  Device& device_;
  cl::Kernel copy_;
};

// The reference, in double: pieces of `channels[i]` channels each, `n` images of `plane` values.
std::vector<double> concatReference(const std::vector<std::vector<double>>& pieces, const std::vector<int>& channels,
                                    int n, int plane);
std::vector<std::vector<double>> splitReference(const std::vector<double>& whole, const std::vector<int>& channels,
                                                int n, int plane);

}  // namespace tuv
