#include "host/nn/render.hpp"

#include <algorithm>
#include <cmath>

namespace tuv {

namespace {
constexpr int kBoundRun = 64;       // dImage values per work-item of nn_render_gradient_bound; BOUND_RUN
constexpr cl_uint kInputArgs = 13;  // the arguments setInputs sets; each kernel's own follow

std::string renderBuildOptions() {
  return buildOptions({{"RENDER_CHANNELS", kRenderChannels}, {"BOUND_RUN", kBoundRun}});
}

int texPlaneOf(const AtlasLayout& atlas) { return atlas.width() * atlas.height(); }
}  // namespace

Render::Render(TensorPool& pool, const AtlasLayout& atlas, const std::array<float, 3>& background)
    : pool_(pool), atlas_(atlas) {
  if (atlas.tile < 2) throw Error("render: tiles of " + std::to_string(atlas.tile) + " texels have no 2 x 2 footprint");
  for (int c = 0; c < 4; ++c) background_.s[c] = c < 3 ? background[c] : 0.0f;
  Device& d = pool.device();
  const std::vector<int32_t> table = atlas.tileOffsetTable();
  tileOffsets_ = cl::Buffer(d.context(), CL_MEM_READ_ONLY, table.size() * sizeof(cl_int));
  d.queue().enqueueWriteBuffer(tileOffsets_, CL_TRUE, 0, table.size() * sizeof(cl_int), table.data());
  accumulators_ = Tensor(pool, {2 * kRenderChannels * static_cast<int64_t>(texPlaneOf(atlas))});
  d.queue().enqueueFillBuffer(accumulators_.buffer(), cl_uint(0), 0, accumulators_.bytes());
  bound_ = Tensor(pool, {1});
  forward_ = d.kernel("nn_render.cl", "nn_render_forward", renderBuildOptions());
  gradientBound_ = d.kernel("nn_render.cl", "nn_render_gradient_bound", renderBuildOptions());
  backward_ = d.kernel("nn_render.cl", "nn_render_backward", renderBuildOptions());
  resolve_ = d.kernel("nn_render.cl", "nn_render_resolve", renderBuildOptions());
}

Nchw Render::check(const Tensor& uv, const Tensor& part, const Tensor& texture, const Tensor* coverage) const {
  const Nchw s = nchwOf(uv, "render", "uv");
  if (s.c != 2) throw Error("render: uv of shape " + shapeText(uv.shape()) + " is not N x 2 x H x W");
  requireShape(part, {s.n, 1, s.h, s.w}, "render", "part");
  requireShape(texture, {kRenderChannels, atlas_.height(), atlas_.width()}, "render", "texture");
  if (coverage) requireShape(*coverage, {1, atlas_.height(), atlas_.width()}, "render", "coverage");
  return {s.n, kRenderChannels, s.h, s.w};
}

void Render::setInputs(cl::Kernel& k, const Tensor& uv, const Tensor& part, const Tensor& texture,
                       const Tensor* coverage, int pixels, int plane) {
  // Without a coverage the kernel reads none: any buffer will do for the argument.
  setArgs(k, uv.buffer(), part.buffer(), texture.buffer(), coverage ? coverage->buffer() : texture.buffer(),
          coverage ? 1 : 0, tileOffsets_, atlas_.parts(), atlas_.tile, atlas_.width(), texPlaneOf(atlas_), plane,
          pixels, background_);
}

void Render::forward(const Tensor& uv, const Tensor& part, const Tensor& texture, Tensor& image,
                     const Tensor* coverage) {
  const Nchw s = check(uv, part, texture, coverage);
  requireShape(image, {s.n, s.c, s.h, s.w}, "render", "image");
  const int pixels = s.n * s.plane();
  if (pixels == 0) return;
  setInputs(forward_, uv, part, texture, coverage, pixels, s.plane());
  forward_.setArg(kInputArgs, image.buffer());
  launch(pool_.device().queue(), forward_, pixels, kLayerLocal);
}

void Render::backward(const Tensor& uv, const Tensor& part, const Tensor& texture, const Tensor& dImage, Tensor& dUv,
                      Tensor& dTexture, GradientMode mode, const Tensor* coverage) {
  const Nchw s = check(uv, part, texture, coverage);
  requireShape(dImage, {s.n, s.c, s.h, s.w}, "render", "image gradient");
  requireShape(dUv, uv.shape(), "render", "uv gradient");
  requireShape(dTexture, texture.shape(), "render", "texture gradient");
  cl::CommandQueue& q = pool_.device().queue();
  const int pixels = s.n * s.plane(), values = static_cast<int>(texture.count());
  q.enqueueFillBuffer(bound_.buffer(), cl_uint(0), 0, bound_.bytes());
  if (pixels > 0) {
    setArgs(gradientBound_, dImage.buffer(), s.count(), bound_.buffer());
    launch(q, gradientBound_, (s.count() + kBoundRun - 1) / kBoundRun, kLayerLocal);
    setInputs(backward_, uv, part, texture, coverage, pixels, s.plane());
    backward_.setArg(kInputArgs, dImage.buffer());
    backward_.setArg(kInputArgs + 1, bound_.buffer());
    backward_.setArg(kInputArgs + 2, dUv.buffer());
    backward_.setArg(kInputArgs + 3, accumulators_.buffer());
    launch(q, backward_, pixels, kLayerLocal);
  }
  setArgs(resolve_, accumulators_.buffer(), bound_.buffer(), pixels, values, mode == GradientMode::Accumulate ? 1 : 0,
          dTexture.buffer());
  launch(q, resolve_, values, kLayerLocal);
}

// ----------------------------------------------------------------- reference

namespace {
// A pixel's footprint as the kernel's (nn_render.cl, footprintOf), in double (positions in
// double: AtlasLayout::footprint takes floats, too coarse for finite differences).
struct FootprintRef {
  bool hit = false;
  double fx = 0, fy = 0, sum = 0, a[4] = {}, w[4] = {};
  size_t texel[4] = {};
};

FootprintRef footprintRef(const RenderInputs& in, const AtlasLayout& atlas, const std::vector<int32_t>& tileOffsets,
                          size_t pixel, int image, int q) {
  FootprintRef f;
  const double value = in.part[pixel];
  const int p = static_cast<int>(value);
  if (!(value >= 1 && value <= atlas.parts() && p == value)) return f;
  const size_t plane = size_t(in.h) * in.w;
  const double u = in.uv[2 * image * plane + q], v = in.uv[(2 * image + 1) * plane + q];
  const double span = atlas.tile - 1;
  const double px = std::fmin(std::fmax(u, 0.0), 1.0) * span, py = (1 - std::fmin(std::fmax(v, 0.0), 1.0)) * span;
  const int x0 = std::min(static_cast<int>(px), atlas.tile - 2), y0 = std::min(static_cast<int>(py), atlas.tile - 2);
  f.fx = px - x0;
  f.fy = py - y0;
  const size_t corner = size_t(tileOffsets[p]) + size_t(y0) * atlas.width() + x0;
  const size_t step[4] = {0, 1, size_t(atlas.width()), size_t(atlas.width()) + 1};
  const double b[4] = {(1 - f.fx) * (1 - f.fy), f.fx * (1 - f.fy), (1 - f.fx) * f.fy, f.fx * f.fy};
  for (int k = 0; k < 4; ++k) {
    f.texel[k] = corner + step[k];
    f.a[k] = in.coverage.empty() ? 1.0 : in.coverage[f.texel[k]];
    f.w[k] = b[k] * f.a[k];
    f.sum += f.w[k];
  }
  f.hit = f.sum > 0;
  return f;
}

double blendRef(const RenderInputs& in, const FootprintRef& f, size_t channelStart) {
  double s = 0;
  for (int k = 0; k < 4; ++k) s += f.w[k] * in.texture[channelStart + f.texel[k]];
  return s / f.sum;
}
}  // namespace

std::vector<double> renderReference(const RenderInputs& in, const AtlasLayout& atlas,
                                    const std::array<double, 3>& background) {
  const size_t plane = size_t(in.h) * in.w, texPlane = texPlaneOf(atlas);
  const std::vector<int32_t> tileOffsets = atlas.tileOffsetTable();
  std::vector<double> image(size_t(in.n) * kRenderChannels * plane);
  for (int n = 0; n < in.n; ++n)
    for (size_t q = 0; q < plane; ++q) {
      const FootprintRef f = footprintRef(in, atlas, tileOffsets, n * plane + q, n, static_cast<int>(q));
      for (int c = 0; c < kRenderChannels; ++c)
        image[(size_t(n) * kRenderChannels + c) * plane + q] = f.hit ? blendRef(in, f, c * texPlane) : background[c];
    }
  return image;
}

RenderGradients renderBackwardReference(const RenderInputs& in, const AtlasLayout& atlas,
                                        const std::vector<double>& dImage) {
  const size_t plane = size_t(in.h) * in.w, texPlane = texPlaneOf(atlas);
  const std::vector<int32_t> tileOffsets = atlas.tileOffsetTable();
  RenderGradients g{std::vector<double>(in.uv.size(), 0.0), std::vector<double>(in.texture.size(), 0.0)};
  const double span = atlas.tile - 1;
  for (int n = 0; n < in.n; ++n)
    for (size_t q = 0; q < plane; ++q) {
      const FootprintRef f = footprintRef(in, atlas, tileOffsets, n * plane + q, n, static_cast<int>(q));
      if (!f.hit) continue;
      double e[4] = {0, 0, 0, 0};
      for (int c = 0; c < kRenderChannels; ++c) {
        const double d = dImage[(size_t(n) * kRenderChannels + c) * plane + q];
        const double out = blendRef(in, f, c * texPlane);
        for (int k = 0; k < 4; ++k) {
          e[k] += f.a[k] * d * (in.texture[c * texPlane + f.texel[k]] - out) / f.sum;
          g.dTexture[c * texPlane + f.texel[k]] += d * f.w[k] / f.sum;
        }
      }
      const double dfx = (1 - f.fy) * (e[1] - e[0]) + f.fy * (e[3] - e[2]);
      const double dfy = (1 - f.fx) * (e[2] - e[0]) + f.fx * (e[3] - e[1]);
      const size_t iu = 2 * n * plane + q, iv = (2 * n + 1) * plane + q;
      const double u = in.uv[iu], v = in.uv[iv];
      g.dUv[iu] = u >= 0 && u <= 1 ? dfx * span : 0;
      g.dUv[iv] = v >= 0 && v <= 1 ? -dfy * span : 0;
    }
  return g;
}

}  // namespace tuv
