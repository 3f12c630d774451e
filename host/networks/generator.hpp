#pragma once
// The TemporalUV generator G (the official tools/net.py `generator`): raw IUV in,
// coherent IUV out. Input N x (25 one-hot parts + U + V) x H x W (the SMPL-style input: U, V
// alone, N x 2 x H x W); a K x K convolution to C
// channels and LeakyReLU; B residual blocks (conv - LeakyReLU - conv - LeakyReLU, plus the
// block's input, no normalisation); a K x K convolution to 25 part logits and 2 channels whose
// tanh is added to the input's U, V. Fully convolutional: any H, W. Not in the official: a part
// skip, partSkip x the input's one-hot body parts added to their logits, so that G starts by
// copying the raw part map, as it starts from the raw U, V, and learns where to change it.
// Also not in the official: temporal context, the input of frames t-k..t+k stacked
// (frame t's channels first, then t-1 .. t-k, then t+1 .. t+k), the output frame t's; the skips
// (U, V and the part skip) take frame t's; with `meanBase`, U, V's skip takes the mean of the
// frames' U, V where their part is frame t's (ContextMean, the trivial baseline of tuv smooth).
#include <cstdint>
#include <memory>
#include <vector>

#include "host/core/uvmap.hpp"
#include "host/nn/activation.hpp"
#include "host/nn/channels.hpp"
#include "host/nn/context_mean.hpp"
#include "host/nn/conv2d.hpp"
#include "host/nn/elementwise.hpp"
#include "host/nn/model.hpp"

namespace tuv {

struct GeneratorShape {
  int parts = kPartClasses;  // one-hot part channels in, part logits out
  int channels = 128;        // C
  int blocks = 30;           // B (the official 20 for SMPL input)
  int kernel = 7;            // K, every convolution (padding K / 2: the size is kept)
  double slope = 0.2;        // LeakyReLU's
  double partSkip = 0;       // x the input's one-hot body parts, added to their logits (0: the official)
  bool partsIn = true;       // the raw parts' one-hot in the input (false: the SMPL-style input, U, V alone)
  int context = 0;           // k: the neighbours on each side in the input (0: one frame, the official)
  bool meanBase = false;     // U, V's skip from ContextMean, not frame t's (needs context and parts in)
  int frameChannels() const { return (partsIn ? parts : 0) + 2; }  // one frame's share of the input
  int inputChannels() const { return frameChannels() * (2 * context + 1); }
  int outputChannels() const { return parts + 2; }
  int64_t parameterCount() const;
  // The paper's: 128 channels, 30 blocks, 7 x 7 (forward + backward of 32 crops of 32 x 32: 40 s
  // on a 2-core Xeon). The CPU preset: 32 channels, 6 blocks, 5 x 5 (8 triplets, 24 crops: 0.34 s
  // there; `tuv bench`, generator_step). Not yet tuned for what it learns.
  static GeneratorShape paper();
  static GeneratorShape cpu();
};

// The frames of G's input relative to frame t, in the order they are stacked: 0, -1 .. -k, 1 .. k.
std::vector<int> contextOffsets(int context);

class Generator : public Model {
 public:
  Generator(TensorPool& pool, const GeneratorShape& shape, uint64_t seed);

  // out (N x outputChannels x H x W) = G(in); keeps what backward() needs.
  void forward(const Tensor& in, Tensor& out);
  // The parameters' gradients (overwritten) from dOut, for the last forward's input; dIn when
  // given (the gradient through the skip to the input's U, V included).
  void backward(const Tensor& dOut, Tensor* dIn);

  // The U, V rows of the output convolution set to zero: G then starts as the identity on U, V
  // (the tanh residual is 0) and training starts from the raw UVs rather than from noise.
  void zeroUvResidual();
  // What the last forward added U, V's residual to (N x 2 x H x W): frame t's U, V, or their mean
  // with meanBase.
  const Tensor& uvBase() const { return base_; }

  std::vector<std::pair<std::string, Tensor*>> namedParameters() override;
  std::vector<Tensor*> gradients() override;
  const GeneratorShape& shape() const { return shape_; }

 private:
  struct Block {
    std::unique_ptr<Conv2d> first, second;
    Tensor a1, b1, a2;  // the forward's pre-activations and first activation, for backward
  };
  std::vector<int64_t> withChannels(const Tensor& like, int channels) const;
  // parts' body-part channels += partSkip x from's (both N x parts x H x W; the background kept):
  // the part skip in the forward, and its input gradient in the backward.
  void accumulateBodyParts(Tensor& parts, const Tensor& from);
  // An input (or its gradient) as frame t's parts (with partsIn), frame t's U, V and the
  // neighbours' channels (with context).
  void splitInput(const Tensor& in, Tensor& parts, Tensor& uv, Tensor& neighbours);

  TensorPool& pool_;
  GeneratorShape shape_;
  std::unique_ptr<Conv2d> input_, output_;
  std::vector<Block> blocks_;
  ActivationLayer leaky_, tanh_;
  Channels channels_;
  Elementwise add_;
  std::unique_ptr<ContextMean> mean_;  // with shape.meanBase
  const Tensor* in_ = nullptr;         // the last forward's input
  Tensor a0_;                          // input conv's pre-activation
  std::vector<Tensor> features_;       // the blocks' inputs, then the output conv's input
  Tensor z_, zParts_, zUv_;            // output conv and its split
  Tensor base_;                        // uvBase()
};

// The forward in double, for the tests: `weights` in namedParameters() order, x N x inputChannels() x H x W.
std::vector<double> generatorReference(const GeneratorShape& shape, const std::vector<std::vector<double>>& weights,
                                       const std::vector<double>& x, int n, int h, int w);

}  // namespace tuv
