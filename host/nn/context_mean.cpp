#include "host/nn/context_mean.hpp"

#include "host/nn/layer_shapes.hpp"

namespace tuv {

ContextMean::ContextMean(Device& device, int frames, int parts) : device_(device), frames_(frames), parts_(parts) {
  if (frames < 1 || parts < 1)
    throw Error("context mean: frames and parts must be positive, not " + std::to_string(frames) + " and " +
                std::to_string(parts));
  forward_ = device.kernel("nn_context_mean.cl", "nn_context_mean");
  backward_ = device.kernel("nn_context_mean.cl", "nn_context_mean_backward");
}

void ContextMean::check(const Tensor& in, const Tensor& base) const {
  const Nchw s = nchwOf(in, "context mean", "input");
  if (s.c != int64_t(frames_) * (parts_ + 2))
    throw Error("context mean: input of shape " + shapeText(in.shape()) + " has not " + std::to_string(frames_) +
                " frames of " + std::to_string(parts_) + " parts and U, V");
  requireShape(base, {s.n, 2, s.h, s.w}, "context mean", "base");
}

void ContextMean::forward(const Tensor& in, Tensor& base) {
  check(in, base);
  const Nchw s = nchwOf(in, "context mean", "input");
  const int pixels = static_cast<int>(s.n * s.plane());
  if (pixels == 0) return;
  setArgs(forward_, in.buffer(), frames_, parts_, static_cast<int>(s.plane()), pixels, base.buffer());
  launch(device_.queue(), forward_, pixels, kLayerLocal);
}

void ContextMean::backwardAccumulate(const Tensor& in, const Tensor& dBase, Tensor& dIn) {
  check(in, dBase);
  requireShape(dIn, in.shape(), "context mean", "input gradient");
  const Nchw s = nchwOf(in, "context mean", "input");
  const int pixels = static_cast<int>(s.n * s.plane());
  if (pixels == 0) return;
  setArgs(backward_, in.buffer(), frames_, parts_, static_cast<int>(s.plane()), pixels, dBase.buffer(), dIn.buffer());
  launch(device_.queue(), backward_, pixels, kLayerLocal);
}

std::vector<double> contextMeanReference(const std::vector<double>& x, int n, int plane, int frames, int parts) {
  const size_t frame = size_t(parts + 2) * plane;
  std::vector<double> base(size_t(n) * 2 * plane);
  for (int b = 0; b < n; ++b)
    for (int p = 0; p < plane; ++p) {
      const size_t first = size_t(b) * frames * frame + p;
      auto partOf = [&](int f) {
        int best = 0;
        for (int k = 1; k < parts; ++k)
          if (x[first + f * frame + size_t(k) * plane] > x[first + f * frame + size_t(best) * plane]) best = k;
        return best;
      };
      const int part = partOf(0);
      double u = 0, v = 0;
      int count = 0;
      for (int f = 0; f < (part == 0 ? 1 : frames); ++f) {
        if (partOf(f) != part) continue;
        u += x[first + f * frame + size_t(parts) * plane];
        v += x[first + f * frame + size_t(parts + 1) * plane];
        ++count;
      }
      base[(size_t(b) * 2) * plane + p] = u / count;
      base[(size_t(b) * 2 + 1) * plane + p] = v / count;
    }
  return base;
}

}  // namespace tuv
