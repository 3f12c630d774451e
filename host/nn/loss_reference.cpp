// The C++ references of the loss kernels (host/nn/loss.hpp), in double: what the device tests
// compare against, and the central differences check.
#include <climits>
#include <cmath>
#include <limits>

#include "host/core/uvmap.hpp"
#include "host/nn/loss.hpp"
#include "host/nn/loss_shapes.hpp"

namespace tuv {

using loss_shapes::orderOf;
using loss_shapes::planeOf;
using loss_shapes::withChannels;

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void clearGradient(std::vector<double>* gradient, size_t n) {
  if (gradient) gradient->assign(n, 0.0);
}

// tf.image.image_gradients of one N x C x H x W tensor (dy, dx), the last row / column zero.
struct Differences {
  std::vector<double> dy, dx;
};
Differences imageGradients(const std::vector<int64_t>& shape, const std::vector<double>& u) {
  const int64_t h = shape[2], w = shape[3];
  Differences d{std::vector<double>(u.size(), 0.0), std::vector<double>(u.size(), 0.0)};
  for (size_t i = 0; i < u.size(); ++i) {
    const int64_t y = (i / w) % h, x = i % w;
    if (y < h - 1) d.dy[i] = u[i + w] - u[i];
    if (x < w - 1) d.dx[i] = u[i + 1] - u[i];
  }
  return d;
}

// gradient += the transpose of imageGradients applied to (gy, gx): d(sum gy dy + gx dx)/du.
void addGradientsTransposed(const std::vector<int64_t>& shape, const Differences& g, std::vector<double>& gradient) {
  const int64_t h = shape[2], w = shape[3];
  for (size_t i = 0; i < gradient.size(); ++i) {
    const int64_t y = (i / w) % h, x = i % w;
    if (y < h - 1) {
      gradient[i + w] += g.dy[i];
      gradient[i] -= g.dy[i];
    }
    if (x < w - 1) {
      gradient[i + 1] += g.dx[i];
      gradient[i] -= g.dx[i];
    }
  }
}

// The one-channel mask's weight for element i of an N x C x H x W tensor (1 without a mask).
double pixelMask(const RefTensor* mask, const std::vector<int64_t>& shape, size_t i) {
  if (!mask) return 1.0;
  const int64_t plane = shape[2] * shape[3];
  return mask->data[(i / (shape[1] * plane)) * plane + i % plane];
}
}  // namespace

// 0.training_with_UV.py, training graph: loss_I = tf.reduce_mean(tf.nn.softmax_cross_entropy_with_logits(
// logits = IUV_fulfilled[:batch_size,:,:,:25], labels = out_col[:batch_size,:,:,:25])), the labels the
// one-hot np.eye(25)[ref_I].
double crossEntropyReference(const RefTensor& logits, const RefTensor& target, std::vector<double>* gradient,
                             const RefTensor* pixelWeight) {
  const int64_t plane = logits.shape[2] * logits.shape[3];
  const size_t pixels = target.data.size();
  clearGradient(gradient, logits.data.size());
  double sum = 0;
  for (size_t p = 0; p < pixels; ++p) {
    const size_t base = (p / plane) * kPartClasses * plane + p % plane;
    double m = -INFINITY;
    for (int c = 0; c < kPartClasses; ++c) m = std::max(m, logits.data[base + c * plane]);
    double z = 0;
    for (int c = 0; c < kPartClasses; ++c) z += std::exp(logits.data[base + c * plane] - m);
    const double t = target.data[p];
    if (!(t >= 0 && t <= kMaxPart && t == std::floor(t))) {
      sum = kNaN;
      continue;
    }
    const int k = static_cast<int>(t);
    const double w = pixelWeight ? pixelWeight->data[p] : 1;
    sum += w * (m + std::log(z) - logits.data[base + k * plane]);
    if (gradient)
      for (int c = 0; c < kPartClasses; ++c)
        (*gradient)[base + c * plane] = (std::exp(logits.data[base + c * plane] - m) / z - (c == k)) * w / pixels;
  }
  return sum / pixels;
}

// 0.training_with_UV.py: disc_loss_disc_UV / disc_loss_gen_UV / gen_GAN_loss_UV (and _temp) =
// tf.reduce_mean(tf.nn.sigmoid_cross_entropy_with_logits(logits=..., labels=tf.ones_like / zeros_like)).
double bceReference(const RefTensor& logits, const RefTensor* target, double label, std::vector<double>* gradient) {
  const size_t n = logits.data.size();
  clearGradient(gradient, n);
  double sum = 0;
  for (size_t i = 0; i < n; ++i) {
    const double x = logits.data[i], t = target ? target->data[i] : label;
    sum += std::max(x, 0.0) - x * t + std::log1p(std::exp(-std::abs(x)));
    if (gradient) (*gradient)[i] = (1 / (1 + std::exp(-x)) - t) / n;
  }
  return sum / n;
}

// 0.training_with_UV.py: loss_l2 = tf.reduce_mean(tf.square(IUV_fulfilled_raw[:batch_size,:,:,25:] -
// ref_IUV_tf_raw[:batch_size,:,:,25:])) (times 255*255); L1 and the mask are this project's.
double distanceReference(Distance kind, const RefTensor& prediction, const RefTensor& target, const RefTensor* mask,
                         std::vector<double>* gradient) {
  const size_t n = prediction.data.size();
  const bool broadcast = mask && mask->shape != prediction.shape;
  clearGradient(gradient, n);
  double sum = 0;
  for (size_t i = 0; i < n; ++i) {
    const double m = !mask ? 1.0 : broadcast ? pixelMask(mask, prediction.shape, i) : mask->data[i];
    const double d = prediction.data[i] - target.data[i];
    sum += m * (kind == Distance::L2 ? d * d : std::abs(d));
    if (gradient) (*gradient)[i] = m * (kind == Distance::L2 ? 2 * d : double((d > 0) - (d < 0))) / n;
  }
  return sum / n;
}

// 0.training_with_UV.py: dx_gen_image, dy_gen_image = tf.image.image_gradients(IUV_fulfilled[:batch_size,:,:,25:]);
// dx_image, dy_image = tf.image.image_gradients(out_col[:batch_size,:,:,25:]); loss_gradient =
// (tf.reduce_mean(tf.square(dx_image-dx_gen_image)) + tf.reduce_mean(tf.square(dy_image-dy_gen_image))) * 2 / 10
// (the 2 / 10 is the caller's weight here, official_loss::kUvGradient).
double uvGradientReference(const RefTensor& prediction, const RefTensor& target, std::vector<double>* gradient) {
  const size_t n = prediction.data.size();
  const Differences p = imageGradients(prediction.shape, prediction.data);
  const Differences t = imageGradients(target.shape, target.data);
  double sy = 0, sx = 0;
  Differences g{std::vector<double>(n), std::vector<double>(n)};
  for (size_t i = 0; i < n; ++i) {
    sy += (t.dy[i] - p.dy[i]) * (t.dy[i] - p.dy[i]);
    sx += (t.dx[i] - p.dx[i]) * (t.dx[i] - p.dx[i]);
    g.dy[i] = 2 * (p.dy[i] - t.dy[i]) / n;
    g.dx[i] = 2 * (p.dx[i] - t.dx[i]) / n;
  }
  clearGradient(gradient, n);
  if (gradient) addGradientsTransposed(prediction.shape, g, *gradient);
  return sy / n + sx / n;
}

// 0.training_with_UV.py, use_TEMP_GAN: IUV_value_gen (the 3 frames' UV in 0..255, frame f in channels 2f, 2f+1)
//   loss_uv_gradient_spatial = sum over f of tf.reduce_mean(tf.square(tf.multiply(dx_IUV[f], mask_f)))
//                              + tf.reduce_mean(tf.square(tf.multiply(dy_IUV[f], mask_f)))
//   loss_uv_gradient_temporal = tf.reduce_mean(tf.square(tf.multiply(uv_0 - uv_1, mask_12))) + (... uv_1 - uv_2,
//   mask_23) loss_uv_second_gradient_temporal = tf.reduce_mean(tf.square(tf.multiply(uv_0 - 2*uv_1 + uv_2, mask_123)))
// each mean over batch*H*W*2 = E. The official masks are 0/1, where square(d m) = m d^2; this
// project weights linearly (m d^2) for any mask.
double smoothnessReference(Smoothness kind, int frames, const RefTensor& uv, const RefTensor* mask,
                           std::vector<double>* gradient) {
  const size_t n = uv.data.size(), e = n / frames;
  const std::vector<int64_t>& s = uv.shape;
  clearGradient(gradient, n);
  double sum = 0;
  if (kind == Smoothness::Spatial) {
    const Differences d = imageGradients(s, uv.data);
    Differences g{std::vector<double>(n), std::vector<double>(n)};
    for (size_t i = 0; i < n; ++i) {
      const double m = pixelMask(mask, s, i);
      sum += m * (d.dy[i] * d.dy[i] + d.dx[i] * d.dx[i]);
      g.dy[i] = 2 * m * d.dy[i] / e;
      g.dx[i] = 2 * m * d.dx[i] / e;
    }
    if (gradient) addGradientsTransposed(s, g, *gradient);
    return sum / e;
  }
  for (int f = 0; f + orderOf(kind) < frames; ++f)
    for (size_t i = 0; i < e; ++i) {
      const size_t a = f * e + i, b = a + e, c = b + e;
      if (kind == Smoothness::Temporal) {
        const double w = pixelMask(mask, s, a) * pixelMask(mask, s, b), d = uv.data[a] - uv.data[b];
        sum += w * d * d;
        if (gradient) {
          (*gradient)[a] += 2 * w * d / e;
          (*gradient)[b] -= 2 * w * d / e;
        }
      } else {
        const double w = pixelMask(mask, s, a) * pixelMask(mask, s, b) * pixelMask(mask, s, c);
        const double d = uv.data[a] - 2 * uv.data[b] + uv.data[c];
        sum += w * d * d;
        if (gradient) {
          (*gradient)[a] += 2 * w * d / e;
          (*gradient)[b] -= 4 * w * d / e;
          (*gradient)[c] += 2 * w * d / e;
        }
      }
    }
  return sum / e;
}

// 0.training_with_UV.py: I_value = the argmax of tf.nn.softmax(IUV_fulfilled[:,:,:,:25]).
RefTensor partsFromLogitsReference(const RefTensor& logits) {
  const std::vector<int64_t> shape = withChannels(logits.shape, 1);
  const int64_t plane = planeOf(shape);
  RefTensor parts{shape, std::vector<double>(shape[0] * plane)};
  for (size_t p = 0; p < parts.data.size(); ++p) {
    const size_t base = (p / plane) * kPartClasses * plane + p % plane;
    int best = 0;
    for (int c = 1; c < kPartClasses; ++c)
      if (logits.data[base + c * plane] > logits.data[base + best * plane]) best = c;
    parts.data[p] = best;
  }
  return parts;
}

// 0.training_with_UV.py, condition_1 (and _2, _3): dx_I_1, dy_I_1 = tf.image.image_gradients(I_value), then for x, y in
// range(-3, 4): the gradients of tf.roll(I_value, [x, y], [1, 2]), dx_I_1 = tf.where(tf.greater(dx_I_1, dx_I_1_1),
// dx_I_1, dx_I_1_1) (and dy); condition = dx_I_1 == 0 and dy_I_1 == 0 and I_value in {2, 9, 10}. Literally: roll,
// differentiate, take the maximum.
RefTensor smoothnessMaskReference(const RefTensor& parts) {
  const std::vector<int64_t>& s = parts.shape;
  const int64_t h = s[2], w = s[3], plane = h * w, r = official_loss::kSmoothEdgeRadius;
  Differences most = imageGradients(s, parts.data);
  for (int64_t ry = -r; ry <= r; ++ry)
    for (int64_t rx = -r; rx <= r; ++rx) {
      RefTensor rolled{s, std::vector<double>(parts.data.size())};
      for (size_t i = 0; i < parts.data.size(); ++i) {  // tf.roll: out[y, x] = in[y - ry, x - rx], wrapping
        const int64_t b = i / plane, y = (i % plane) / w, x = i % w;
        rolled.data[i] = parts.data[b * plane + ((y - ry) % h + h) % h * w + ((x - rx) % w + w) % w];
      }
      const Differences d = imageGradients(s, rolled.data);
      for (size_t i = 0; i < parts.data.size(); ++i) {
        most.dy[i] = most.dy[i] > d.dy[i] ? most.dy[i] : d.dy[i];
        most.dx[i] = most.dx[i] > d.dx[i] ? most.dx[i] : d.dx[i];
      }
    }
  RefTensor mask{s, std::vector<double>(parts.data.size())};
  for (size_t i = 0; i < parts.data.size(); ++i) {
    bool kept = false;
    for (int part : official_loss::kSmoothParts) kept = kept || parts.data[i] == part;
    mask.data[i] = kept && most.dy[i] == 0 && most.dx[i] == 0 ? 1.0 : 0.0;
  }
  return mask;
}

}  // namespace tuv
