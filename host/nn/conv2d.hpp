#pragma once
// 2-D convolution of the network engine, forward and backward (dW, db, dx), with a
// C++ reference in double. Two ways to run it, the same arithmetic:
//   Packed   the columns of x written straight into the packed GEMM's panels (kernels/nn_conv.cl,
//            nn_gemm.cl), a chunk of images at a time so the columns fit kColumnBudget;
//   ClBlast  clBLAST's Im2col / Gemm / Col2im per image, the library's tuned kernels.
// Auto picks Packed on CPU devices, where it measured several times faster on PoCL
// (`tuv bench`: conv_packed, conv_clblast), and clBLAST on GPUs and accelerators, whose vendors' parameters
// clBLAST carries. The choice is fixed per device type, not timed at run time, so a seed gives
// the same bits on every run.
#include <cstdint>
#include <vector>

#include "host/nn/gemm.hpp"
#include "host/nn/tensor.hpp"

namespace tuv {

struct Conv2dShape {
  int inChannels = 1, outChannels = 1;
  int kernel = 1;  // square, K x K
  int stride = 1;
  int pad = 0;  // zeros on every side; the paper's "same" 7x7 is pad 3, its 4x4 stride-2 pad 1
  bool bias = true;
  int outputSize(int input) const { return (input + 2 * pad - kernel) / stride + 1; }
  int64_t columnRows() const { return int64_t(inChannels) * kernel * kernel; }
};

enum class ConvAlgorithm { Auto, Packed, ClBlast };
const char* convAlgorithmName(ConvAlgorithm algorithm);

struct ConvOptions {
  ConvAlgorithm algorithm = ConvAlgorithm::Auto;
  // The most bytes of packed columns the packed path holds at once (a chunk of images, one at
  // least); its scratch memory is about 3x this in the backward pass.
  size_t columnBudget = size_t(64) << 20;
};

class Conv2d {
 public:
  // Error for a shape that cannot work (no channels, kernel < 1, stride < 1, pad < 0).
  Conv2d(TensorPool& pool, const Conv2dShape& shape, const ConvOptions& options = {});
  // He-normal weights for a following LeakyReLU of `slope` (0: ReLU), a zero bias.
  void initialise(uint64_t seed, double slope);

  // y's shape for x: Error unless x is N x inChannels x H x W with H, W >= the kernel (after padding).
  std::vector<int64_t> outputShape(const Tensor& x) const;
  void forward(const Tensor& x, Tensor& y);
  // dWeight and dBias from x and dy, overwritten or added to (mode); dx when given (a first layer
  // needs none).
  void backward(const Tensor& x, const Tensor& dy, Tensor* dx, GradientMode mode = GradientMode::Overwrite);

  std::vector<Tensor*> parameters();  // weight, then bias when it has one
  std::vector<Tensor*> gradients();   // in the same order
  const Conv2dShape& shape() const { return shape_; }
  ConvAlgorithm algorithm() const { return algorithm_; }

  Tensor weight;  // outChannels x inChannels x K x K
  Tensor bias;    // outChannels (zeros and unused without a bias)
  Tensor dWeight, dBias;

 private:
  struct Geometry;
  struct Sampling;
  Geometry geometryOf(const Tensor& x) const;
  Sampling forwardSampling(const Geometry& g) const;
  Sampling inputGradientSampling(const Geometry& g) const;
  bool inputGradientIsConvolution() const;
  MatrixView inputGradientWeights() const;
  cl_uint setSamplingArgs(cl::Kernel& kernel, cl_uint index, const Sampling& s);
  std::pair<const cl::Buffer*, Sampling> padChunk(const Tensor& source, int first, int images, const Sampling& s,
                                                  Tensor& padded);
  void runColumnKernel(cl::Kernel& kernel, const cl::Buffer& in, int first, int cols, const Sampling& s,
                       const cl::Buffer& out, size_t n0, size_t n1);
  void columnsOf(const Tensor& source, const Sampling& s, int first, int images, Tensor& padded, Tensor& columns);
  void convolvePacked(const Tensor& source, const Sampling& s, int images, const Tensor& packedW, int64_t rows,
                      Tensor& out, const Tensor* outBias, int chunk);
  void forwardPacked(const Tensor& x, Tensor& y, const Geometry& g);
  void backwardPacked(const Tensor& x, const Tensor& dy, Tensor* dx, bool accumulate, const Geometry& g);
  void forwardClBlast(const Tensor& x, Tensor& y, const Geometry& g);
  void backwardClBlast(const Tensor& x, const Tensor& dy, Tensor* dx, bool accumulate, const Geometry& g);
  void biasGradient(const Tensor& dy, const Geometry& g, bool accumulate);

  TensorPool& pool_;
  Conv2dShape shape_;
  ConvAlgorithm algorithm_;
  size_t columnBudget_;
  PackedGemm gemm_;
  cl::Kernel im2colPanels_, col2im_, biasPartial_, biasGradient_, addBias_, pad_, implicit_, weightGradient_;
};

// The reference in double: x is N x C x H x W, weight Co x C x K x K, y N x Co x OH x OW.
std::vector<double> conv2dReference(const std::vector<double>& x, int n, int h, int w, const Conv2dShape& shape,
                                    const std::vector<double>& weight, const std::vector<double>& bias);
struct ConvGradients {
  std::vector<double> dx, dWeight, dBias;
};
ConvGradients conv2dBackwardReference(const std::vector<double>& x, int n, int h, int w, const Conv2dShape& shape,
                                      const std::vector<double>& weight, const std::vector<double>& dy);

}  // namespace tuv
