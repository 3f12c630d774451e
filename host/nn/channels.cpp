#include "host/nn/channels.hpp"

#include "host/nn/layer_shapes.hpp"

namespace tuv {

Channels::Channels(Device& device) : device_(device) { copy_ = device.kernel("nn_channels.cl", "nn_copy_channels"); }

void Channels::check(const Tensor& whole, const std::vector<const Tensor*>& pieces) const {
  const Nchw w = nchwOf(whole, "channels", "whole tensor");
  if (pieces.empty()) throw Error("channels: no pieces");
  int64_t sum = 0;
  for (const Tensor* p : pieces) {
    const Nchw s = nchwOf(*p, "channels", "piece");
    if (s.n != w.n || s.h != w.h || s.w != w.w)
      throw Error("channels: a piece of shape " + shapeText(p->shape()) + " with a whole of shape " +
                  shapeText(whole.shape()) + " (N, H and W must agree)");
    sum += s.c;
  }
  if (sum != w.c)
    throw Error("channels: pieces of " + std::to_string(sum) + " channels in all for a whole of shape " +
                shapeText(whole.shape()));
}

void Channels::copy(const Tensor& src, int from, Tensor& dst, int to, int channels) {
  const std::vector<int64_t>& s = src.shape();
  const int n = static_cast<int>(s[0]), plane = static_cast<int>(s[2] * s[3]);
  const int values = n * channels * plane;
  if (values == 0) return;
  setArgs(copy_, src.buffer(), static_cast<int>(s[1]), from, dst.buffer(), static_cast<int>(dst.shape()[1]), to,
          channels, plane, values);
  launch(device_.queue(), copy_, values, kLayerLocal);
}

void Channels::concat(const std::vector<const Tensor*>& pieces, Tensor& whole) {
  check(whole, pieces);
  int at = 0;
  for (const Tensor* p : pieces) {
    const int c = static_cast<int>(p->shape()[1]);
    copy(*p, 0, whole, at, c);
    at += c;
  }
}

void Channels::split(const Tensor& whole, const std::vector<Tensor*>& pieces) {
  check(whole, std::vector<const Tensor*>(pieces.begin(), pieces.end()));
  int at = 0;
  for (Tensor* p : pieces) {
    const int c = static_cast<int>(p->shape()[1]);
    copy(whole, at, *p, 0, c);
    at += c;
  }
}

std::vector<double> concatReference(const std::vector<std::vector<double>>& pieces, const std::vector<int>& channels,
                                    int n, int plane) {
  int total = 0;
  for (int c : channels) total += c;
  std::vector<double> whole(size_t(n) * total * plane);
  int at = 0;
  for (size_t k = 0; k < pieces.size(); ++k) {
    for (int b = 0; b < n; ++b)
      for (int c = 0; c < channels[k]; ++c)
        for (int i = 0; i < plane; ++i)
          whole[(size_t(b) * total + at + c) * plane + i] = pieces[k][(size_t(b) * channels[k] + c) * plane + i];
    at += channels[k];
  }
  return whole;
}

std::vector<std::vector<double>> splitReference(const std::vector<double>& whole, const std::vector<int>& channels,
                                                int n, int plane) {
  int total = 0;
  for (int c : channels) total += c;
  std::vector<std::vector<double>> pieces;
  int at = 0;
  for (int ck : channels) {
    pieces.emplace_back(size_t(n) * ck * plane);
    for (int b = 0; b < n; ++b)
      for (int c = 0; c < ck; ++c)
        for (int i = 0; i < plane; ++i)
          pieces.back()[(size_t(b) * ck + c) * plane + i] = whole[(size_t(b) * total + at + c) * plane + i];
    at += ck;
  }
  return pieces;
}

}  // namespace tuv
