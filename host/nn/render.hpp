#pragma once
// Differentiable rendering of a texture atlas through predicted UVs for the network engine
//, on the device (kernels/nn_render.cl), with its C++ reference in double: the image
// losses see the generator's UVs through it.
//
// Tensors (NCHW float32):
//   uv        N x 2 x H x W   U, V in [0, 1] (clamped, as warp.cl does)
//   part      N x 1 x H x W   DensePose I, integer-valued floats; no gradient. 0, and any value
//                             that is not one of the atlas's parts 1..P (a fraction, NaN), shows
//                             the background
//   texture   3 x TH x TW     the atlas (AtlasLayout: TH = height(), TW = width()), one for the
//                             whole batch, as the official fixed texture t_o
//   coverage  1 x TH x TW     optional: each texel's weight in the blend, the CV_32FC4 atlas's
//                             alpha (0 = hole); without it every texel is covered. No gradient.
//   image     N x 3 x H x W   channel c = the texture's channel c
//
// Forward: exactly warp.cl's bilinear gather (kernels/warp.cl, lookup): texel column U (tile-1),
// row (1 - V)(tile-1) in the part's tile, the 2 x 2 footprint kept inside the tile, weights
// times coverage renormalised, the background where the part is 0 or the four texels are holes.
// (The official image loss, 5.model_training/2.trianing_with_UV_img.py, samples the truncated
// texel forward with a straight-through bilinear gradient; this is bilinear both ways.)
//
// Backward, the derivative of what the forward computes:
//   dUV: out = sum_k w_k a_k c_k / sum_k w_k a_k, differentiated in the footprint's fractions
//        (fx, fy), times d fx / dU = tile-1 and d fy / dV = -(tile-1). On a texel-grid line the
//        forward's cell (the one right of / below it) gives the derivative; U or V outside
//        [0, 1] is clamped, so its derivative is 0 (at exactly 0 or 1 the inside one, as TF's
//        clip_by_value); a footprint of four holes shows the constant background: 0.
//   dTexture: the transpose of the gather, each pixel adding dImage w_k a_k / sum w a into its
//        four texels. PoCL 3.1 has no float atomics, so the sums are kept in 64-bit fixed point
//        (two 32-bit integer atomics with a carry, as warp.cl's splat): integer sums are
//        order-free, the same bits every run. The scale is chosen per backward from the largest
//        |dImage| (m) and the pixel count (n): 2^k with n m 2^k <= 2^61, so no texel's sum can
//        overflow, and each contribution is rounded to a multiple of 2^-k, off by at most
//        n m 2^-60 (under 1e-13 of m for 10^5 pixels); the sum itself is exact and rounded once
//        to float. dImage must be finite (a NaN has no fixed-point value). The atomics are
//        OpenCL 1.1's 32-bit atomic_add and atomic_max on global uint, which PoCL 3.1 has.
#include <array>
#include <vector>

#include "host/core/uvmap.hpp"
#include "host/nn/layer_shapes.hpp"
#include "host/nn/tensor.hpp"

namespace tuv {

constexpr int kRenderChannels = 3;  // the image's and the texture's colours

class Render {
 public:
  // Error when the tile is under 2 texels (no bilinear footprint).
  Render(TensorPool& pool, const AtlasLayout& atlas, const std::array<float, 3>& background = {0, 0, 0});

  void forward(const Tensor& uv, const Tensor& part, const Tensor& texture, Tensor& image,
               const Tensor* coverage = nullptr);
  // dUv (uv's shape) overwritten; dTexture (texture's shape) overwritten, or added to with
  // Accumulate (one texture rendered for several batches).
  void backward(const Tensor& uv, const Tensor& part, const Tensor& texture, const Tensor& dImage, Tensor& dUv,
                Tensor& dTexture, GradientMode mode = GradientMode::Overwrite, const Tensor* coverage = nullptr);

 private:
  // Error unless the inputs fit the layout and each other; the image's N x C x H x W.
  Nchw check(const Tensor& uv, const Tensor& part, const Tensor& texture, const Tensor* coverage) const;
  // The arguments forward and backward share, from uv up to the background.
  void setInputs(cl::Kernel& k, const Tensor& uv, const Tensor& part, const Tensor& texture, const Tensor* coverage,
                 int pixels, int plane);

  TensorPool& pool_;
  AtlasLayout atlas_;
  cl_float4 background_;
  cl::Buffer tileOffsets_;
  Tensor accumulators_;  // 2 words per texture value, zero between backwards
  Tensor bound_;         // the largest |dImage| of a backward, as float bits
  cl::Kernel forward_, gradientBound_, backward_, resolve_;
};

// ----------------------------------------------------------------- reference, in double
struct RenderInputs {
  int n = 0, h = 0, w = 0;
  std::vector<double> uv;        // n x 2 x h x w
  std::vector<double> part;      // n x 1 x h x w
  std::vector<double> texture;   // 3 x atlas height x atlas width
  std::vector<double> coverage;  // 1 x atlas height x atlas width; empty: every texel covered
};
struct RenderGradients {
  std::vector<double> dUv, dTexture;
};
std::vector<double> renderReference(const RenderInputs& in, const AtlasLayout& atlas,
                                    const std::array<double, 3>& background);
RenderGradients renderBackwardReference(const RenderInputs& in, const AtlasLayout& atlas,
                                        const std::vector<double>& dImage);

}  // namespace tuv
