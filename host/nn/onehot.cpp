#include "host/nn/onehot.hpp"

#include "host/nn/layer_shapes.hpp"

namespace tuv {

OneHot::OneHot(Device& device, int classes) : device_(device), classes_(classes) {
  if (classes <= 0) throw Error("onehot: classes must be positive, not " + std::to_string(classes));
  oneHot_ = device.kernel("nn_channels.cl", "nn_one_hot");
}

void OneHot::forward(const Tensor& index, Tensor& y) {
  const Nchw s = nchwOf(index, "onehot", "index");
  if (s.c != 1) throw Error("onehot: index of shape " + shapeText(index.shape()) + " is not N x 1 x H x W");
  requireShape(y, {s.n, classes_, s.h, s.w}, "onehot", "output");
  const Nchw o = nchwOf(y, "onehot", "output");
  if (o.count() == 0) return;
  setArgs(oneHot_, index.buffer(), classes_, s.plane(), o.count(), y.buffer());
  launch(device_.queue(), oneHot_, o.count(), kLayerLocal);
}

std::vector<double> oneHotReference(const std::vector<float>& index, int n, int plane, int classes) {
  std::vector<double> y(size_t(n) * classes * plane, 0.0);
  for (int b = 0; b < n; ++b)
    for (int i = 0; i < plane; ++i) {
      const float v = index[size_t(b) * plane + i];
      for (int k = 0; k < classes; ++k)
        if (v == static_cast<float>(k)) y[(size_t(b) * classes + k) * plane + i] = 1;
    }
  return y;
}

}  // namespace tuv
