#pragma once
// 2-D batch normalisation of the network engine on the device
// (kernels/nn_batchnorm.cl), with the C++ reference in double. Per channel c, over N, H and W:
//   y = gamma_c (x - mean_c) / sqrt(var_c + epsilon) + beta_c
// Train mode: mean and var of the batch (var biased, divided by the count M = N H W), and the
// running averages updated, running = decay running + (1 - decay) batch, with the batch's
// unbiased variance (times M / (M - 1), as TF's fused batch norm and PyTorch do). Eval mode: the
// running averages. The per-channel sums are taken in chunks of BN_CHUNK values added in a
// fixed order, so a forward or backward gives the same bits every run.
//
// Backward keeps no state from the forward: it recomputes the batch statistics from x (train
// mode) or takes the running averages (eval mode) in the layer's mode when it is called, so one
// layer may be applied to several batches (a discriminator on real and on fake) and each be
// backpropagated. The running averages must not change in between in eval mode: each train-mode
// forward changes them.
#include <vector>

#include "host/nn/layer_shapes.hpp"
#include "host/nn/tensor.hpp"

namespace tuv {

struct BatchNormOptions {
  // The official code's (tools/ops.py, batchnorm(): slim.batch_norm(decay=0.9, epsilon=0.001,
  // scale=False)), not TF1's defaults (decay 0.999).
  double epsilon = 1e-3;
  double decay = 0.9;
  // Learn gamma; false keeps it at 1 and leaves it out of parameters() (the official scale=False).
  bool learnScale = true;
};

class BatchNorm2d {
 public:
  // gamma 1, beta 0, running mean 0, running variance 1 (TF's and PyTorch's starts).
  BatchNorm2d(TensorPool& pool, int channels, const BatchNormOptions& options = {});

  // y = BN(x), x and y N x C x H x W. Train mode updates the running averages.
  void forward(const Tensor& x, Tensor& y);
  // dx from dy (x's shape); dGamma and dBeta overwritten, or added to with Accumulate.
  void backward(const Tensor& x, const Tensor& dy, Tensor& dx, GradientMode mode = GradientMode::Overwrite);

  // For Adam, in this order: gamma (when learned), beta; and their gradients.
  std::vector<Tensor*> parameters();
  std::vector<Tensor*> gradients();

  bool training = true;               // batch statistics and running updates; false: the running averages
  Tensor gamma, beta, dGamma, dBeta;  // C each
  Tensor runningMean, runningVar;     // C each

 private:
  // The statistics the normalisation uses, into mean_ and invStd_; `update` moves the running
  // averages (a train-mode forward).
  void statistics(const Tensor& x, const Nchw& s, bool update);
  Nchw checkInput(const Tensor& x, const Tensor& other, const char* what) const;
  int chunksOf(const Nchw& s) const;
  void ensurePartial(const Nchw& s);

  TensorPool& pool_;
  BatchNormOptions options_;
  int channels_;
  Tensor mean_, invStd_;  // per channel: the statistics the normalisation uses
  Tensor sums_;           // per channel: sum dy, sum dy xhat (backward)
  Tensor partial_;        // per channel and chunk: two sums
  cl::Kernel partialStats_, finishStats_, evalStats_, normalize_, partialGrads_, finishGrads_, inputGrad_;
};

// The reference, in double, x of `shape` N x C x H x W.
struct BatchNormStatistics {
  std::vector<double> mean, var;  // per channel; var biased
};
BatchNormStatistics batchStatisticsReference(const std::vector<double>& x, const std::vector<int64_t>& shape);
// The forward with the given statistics (the batch's in train mode, the running ones in eval).
std::vector<double> batchNormReference(const std::vector<double>& x, const std::vector<int64_t>& shape,
                                       const std::vector<double>& gamma, const std::vector<double>& beta,
                                       const BatchNormStatistics& stats, double epsilon);
// running = decay running + (1 - decay) batch, the batch variance times count / (count - 1).
void runningUpdateReference(BatchNormStatistics& running, const BatchNormStatistics& batch, int64_t count,
                            double decay);
struct BatchNormGradients {
  std::vector<double> dx, dGamma, dBeta;
};
// Train mode: the statistics are x's own (their derivatives included); eval mode: `running`.
BatchNormGradients batchNormBackwardReference(const std::vector<double>& x, const std::vector<int64_t>& shape,
                                              const std::vector<double>& gamma, const std::vector<double>& dy,
                                              bool training, const BatchNormStatistics& running, double epsilon);

}  // namespace tuv
