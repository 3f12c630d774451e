#pragma once
// Losses of the network engine, on the device (kernels/nn_loss.cl), each with a C++
// reference in double (for the tests). Every loss has
//   Tensor forward(inputs...)      the loss as a 1-element device tensor; nothing is copied to the
//                                  host (download it to read it);
//   void backward(inputs..., weight, gradient, mode)
//                                  weight * dLoss/dPrediction into `gradient` (the prediction's
//                                  shape): GradientMode::Overwrite writes it, Accumulate adds it to
//                                  what is there, for several losses feeding one prediction.
// A gradient tensor must not be one of the inputs. Where the target is a prediction too, its
// gradient is the negative of the prediction's: backward with -weight into the target's gradient
// (DistanceLoss, UvGradientLoss).
// Sums are deterministic: one term per element, per-chunk partial sums, then one work-item adding
// the chunks in order (as Adam does), so a loss gives the same bits every run.
// Means divide by the number of terms (elements or pixels), as the official tf.reduce_mean does,
// never by a mask's sum: a mask only weights terms (linearly), and a zero mask gives 0, not NaN.
// Which official line each loss follows: loss.cpp, at each reference.
#include <cstdint>
#include <vector>

#include "host/nn/tensor.hpp"

namespace tuv {

// The official weights (5.model_training/0.training_with_UV.py, the phase-1 script), in one place;
// the losses take the caller's weight and hard-code none of them. The official UV terms are on UV
// in 0..255 (IUV_fulfilled = raw * 255) except loss_l2, which is on the raw network UV (0..1) times
// 255^2. For UV in 0..1, as this project keeps it, multiply the gradient and smoothness weights by
// kUvScale^2 (every one of those terms is quadratic in UV). The schedules (l2_factor, uv_factor,
// uv_gradient_factor, ...) and each term's weight: host/networks/loss_terms.hpp.
namespace official_loss {
constexpr double kUvScale = 255;               // UV 0..1 -> 0..255
constexpr double kUvL2 = kUvScale * kUvScale;  // loss_l2 * 255 * 255
constexpr double kUvGradient = 0.2;            // loss_gradient's "* 2 / 10"
constexpr double kCrossEntropy = 1;            // loss_I
constexpr double kGan = 10;                    // gen_GAN_loss_UV / _temp * 10
constexpr double kGanPhaseThree = 30;          // the same in 2.trianing_with_UV_img.py
constexpr double kImageL2 = 1e-2;              // img_loss * 1e-2 (2.trianing_with_UV_img.py)
constexpr double kImageGan = 10;               // gen_GAN_loss_img * 10
constexpr double kSpatialSmoothness = 0.1;     // loss_uv_gradient_spatial * 1e-1 (all three * uv_gradient_factor)
constexpr double kTemporalSmoothness = 1;      // loss_uv_gradient_temporal * 1
constexpr double kSecondOrderSmoothness = 1;   // loss_uv_second_gradient_temporal * 1
constexpr int kSmoothParts[] = {2, 9, 10};     // the parts the smoothness masks keep (condition_*_1)
constexpr int kSmoothEdgeRadius = 3;           // no part edge within this many pixels (the tf.roll loop)
}  // namespace official_loss

// What every loss holds: a kernel writing its terms, one writing its gradient, and the fixed-order
// sum of the terms.
class LossKernels {
 protected:
  LossKernels(TensorPool& pool, const char* termsKernel, const char* backwardKernel);
  // Runs terms_ (its arguments set but `termsArg`, the terms buffer) over n terms and returns
  // scale * (terms[0] + ... + terms[n-1]) as a 1-element tensor.
  Tensor sumTerms(unsigned termsArg, size_t n, double scale);
  void runBackward(size_t n);  // backward_ over n work-items, its arguments set
  TensorPool& pool_;
  cl::Kernel terms_, backward_;

 private:
  cl::Kernel chunkSums_, finish_;
};

// Softmax cross-entropy over the 25 DensePose classes (background and parts 1..24) per pixel.
// logits N x 25 x H x W; target N x 1 x H x W, the class index as an integer-valued float 0..24.
// Mean over the N*H*W pixels; gradient (softmax - onehot) / pixels. A pixel whose target is not an
// integer in 0..24 (NaN included) cannot be refused without a download: it makes the value NaN (seen
// at the first download of the value) and gets a zero gradient (the weights stay finite). With a
// pixel weight (N x 1 x H x W), each pixel's term and gradient are multiplied by its weight (the
// mean still over the N*H*W pixels).
class SoftmaxCrossEntropy : LossKernels {
 public:
  explicit SoftmaxCrossEntropy(TensorPool& pool);
  Tensor forward(const Tensor& logits, const Tensor& target, const Tensor* pixelWeight = nullptr);
  void backward(const Tensor& logits, const Tensor& target, double weight, Tensor& dLogits,
                GradientMode mode = GradientMode::Overwrite);
  void backward(const Tensor& logits, const Tensor& target, const Tensor* pixelWeight, double weight, Tensor& dLogits,
                GradientMode mode = GradientMode::Overwrite);
};

// Sigmoid cross-entropy on logits (the discriminators' real/fake loss), any shape, mean over the
// elements; the target a constant label (0 fake, 1 real; any value in [0, 1] is taken) or a tensor
// of the logits' shape. Stable form max(x, 0) - x t + log(1 + exp(-|x|)); gradient sigmoid(x) - t.
class BceWithLogits : LossKernels {
 public:
  explicit BceWithLogits(TensorPool& pool);
  Tensor forward(const Tensor& logits, double label);
  Tensor forward(const Tensor& logits, const Tensor& target);
  void backward(const Tensor& logits, double label, double weight, Tensor& dLogits,
                GradientMode mode = GradientMode::Overwrite);
  void backward(const Tensor& logits, const Tensor& target, double weight, Tensor& dLogits,
                GradientMode mode = GradientMode::Overwrite);

 private:
  Tensor forwardWith(const Tensor& logits, const Tensor* target, double label);
  void backwardWith(const Tensor& logits, const Tensor* target, double label, double weight, Tensor& dLogits,
                    GradientMode mode);
};

// Mean squared (L2) or absolute (L1) error between a prediction and a target of its shape, each
// term times an optional mask: of the prediction's shape, or N x 1 x H x W for an N x C x H x W
// prediction (broadcast over channels). The mean divides by the prediction's element count,
// whatever the mask (sum(m (p - t)^2) / count). L1's gradient is m sign(p - t), 0 where p == t.
enum class Distance { L2 = 0, L1 = 1 };
class DistanceLoss : LossKernels {
 public:
  DistanceLoss(TensorPool& pool, Distance kind);
  Tensor forward(const Tensor& prediction, const Tensor& target, const Tensor* mask = nullptr);
  void backward(const Tensor& prediction, const Tensor& target, const Tensor* mask, double weight, Tensor& dPrediction,
                GradientMode mode = GradientMode::Overwrite);

 private:
  Distance kind_;
};

// Forward differences of an N x C x H x W image as tf.image.image_gradients takes them:
// dy(y, x) = u(y + 1, x) - u(y, x), dx(y, x) = u(y, x + 1) - u(y, x), zero in the last row /
// column (the zero padding still counts in the mean).

// The official gradient loss: differences of neighbouring pixels of prediction and target along y
// and x compared by L2, mean((dy_t - dy_p)^2) + mean((dx_t - dx_p)^2), each mean over N*C*H*W.
// No mask (the official one has none). Prediction and target N x C x H x W (UV: C = 2). The
// official code takes it, loss_l2 and loss_I on the first frame of each triplet only ([:batch_size]).
class UvGradientLoss : LossKernels {
 public:
  explicit UvGradientLoss(TensorPool& pool);
  Tensor forward(const Tensor& prediction, const Tensor& target);
  void backward(const Tensor& prediction, const Tensor& target, double weight, Tensor& dPrediction,
                GradientMode mode = GradientMode::Overwrite);
};

// The official UV smoothness terms on predicted UV of `frames` consecutive frames (the official
// triplet: 3). Layout as the official code concatenates them: one tensor of batch frames * N,
// frame-major (items [0, N) frame t-1, [N, 2N) frame t, [2N, 3N) frame t+1), C channels (UV: 2).
// The optional mask is frames * N x 1 x H x W, one weight per pixel of each frame; a term over
// several frames takes the product of their masks (the official AND of mask_1, mask_2, mask_3).
// The official masks: SmoothnessMask on each frame's predicted parts.
// With E = N*C*H*W, the elements of one frame:
//   Spatial      sum over frames f of sum(m_f (dy_f^2 + dx_f^2)) / E
//   Temporal     sum over f < frames-1 of sum(m_f m_f+1 (u_f - u_f+1)^2) / E
//   SecondOrder  sum over 0 < f < frames-1 of sum(m_f-1 m_f m_f+1 (u_f-1 - 2 u_f + u_f+1)^2) / E
// frames >= 1, 2 and 3 respectively. The gradient goes to every frame (all are predictions).
enum class Smoothness { Spatial = 0, Temporal = 1, SecondOrder = 2 };
class UvSmoothness : LossKernels {
 public:
  UvSmoothness(TensorPool& pool, Smoothness kind, int frames = 3);
  Tensor forward(const Tensor& uv, const Tensor* mask = nullptr);
  void backward(const Tensor& uv, const Tensor* mask, double weight, Tensor& dUv,
                GradientMode mode = GradientMode::Overwrite);

 private:
  static constexpr unsigned kTemporalArgs = 8;                        // what setTemporalArgs sets
  int64_t frameElements(const Tensor& uv, const Tensor* mask) const;  // checks the shapes; E
  void setTemporalArgs(cl::Kernel& k, const Tensor& uv, const Tensor* mask, int64_t e) const;
  Smoothness kind_;
  int frames_;
};

// The official smoothness mask (condition_1 .. condition_3): 1 where the predicted part is one of
// official_loss::kSmoothParts and no forward difference of the part map within
// kSmoothEdgeRadius pixels (wrapping round the image, as tf.roll does) is positive, else 0. Only a
// step up (to a higher part index, downward or rightward) clears it: the official code takes the
// maximum of the signed differences, so a step down does not (kept as it is). No gradient flows
// through it.
class SmoothnessMask {
 public:
  explicit SmoothnessMask(Device& device);
  // parts (N x 1 x H x W) = the argmax over the 25 logits' channels, the first of equal maxima
  // (tf.argmax; the official argmax of the softmax, equal but where rounding ties two classes).
  void partsFromLogits(const Tensor& logits, Tensor& parts);
  // mask (N x 1 x H x W) from parts (N x 1 x H x W, integer-valued floats).
  void fromParts(const Tensor& parts, Tensor& mask);

 private:
  Device& device_;
  cl::Kernel argmax_, mask_;
};

// The references in double: each returns the loss and, when `gradient` is given, sets it to
// dLoss/dPrediction (weight 1). Same inputs and layouts as the device classes; a target index out
// of 0..24 gives NaN and a zero gradient there; `mask` may be null.
struct RefTensor {
  std::vector<int64_t> shape;
  std::vector<double> data;
};
double crossEntropyReference(const RefTensor& logits, const RefTensor& target, std::vector<double>* gradient,
                             const RefTensor* pixelWeight = nullptr);
double bceReference(const RefTensor& logits, const RefTensor* target, double label, std::vector<double>* gradient);
double distanceReference(Distance kind, const RefTensor& prediction, const RefTensor& target, const RefTensor* mask,
                         std::vector<double>* gradient);
double uvGradientReference(const RefTensor& prediction, const RefTensor& target, std::vector<double>* gradient);
double smoothnessReference(Smoothness kind, int frames, const RefTensor& uv, const RefTensor* mask,
                           std::vector<double>* gradient);
RefTensor partsFromLogitsReference(const RefTensor& logits);
RefTensor smoothnessMaskReference(const RefTensor& parts);

}  // namespace tuv
