// Losses of the network engine (host/nn/loss.hpp; loss.cpp holds the C++ references and names
// the official line each follows). A forward kernel writes one term per element (or pixel) into
// `terms`; nn_loss_chunk_sums and nn_loss_finish add them in a fixed order. A backward kernel
// stores scale * dTerm (scale = weight / divisor), added to what is there when `accumulate`.
#if !defined(LOSS_CHUNK) || !defined(PARTS) || !defined(SMOOTH_PARTS) || !defined(EDGE_RADIUS)
#error "build nn_loss.cl with the host's options: -DLOSS_CHUNK -DPARTS -DSMOOTH_PARTS -DEDGE_RADIUS"
#endif

inline void store(global float* g, int i, float v, int accumulate) { g[i] = accumulate ? g[i] + v : v; }

// ---- the fixed-order sum -------------------------------------------------------------------

kernel void nn_loss_chunk_sums(global const float* terms, int n, global float* partial) {
  const int i = get_global_id(0);
  const int begin = i * LOSS_CHUNK, end = min(begin + LOSS_CHUNK, n);
  float s = 0.0f;
  for (int k = begin; k < end; ++k) s += terms[k];
  if (begin < n) partial[i] = s;
}

kernel void nn_loss_finish(global const float* partial, int chunks, float scale, global float* value) {
  if (get_global_id(0) != 0) return;
  float s = 0.0f;
  for (int k = 0; k < chunks; ++k) s += partial[k];
  value[0] = s * scale;
}

// ---- softmax cross-entropy over PARTS classes ----------------------------------------------

// The class index t as an int, -1 unless an integer in 0..PARTS-1 (NaN included).
inline int classOf(float t) { return t >= 0.0f && t <= PARTS - 1 && t == floor(t) ? (int)t : -1; }

// The first maximum of one pixel's logits (at logits[base + c * plane]).
inline int firstMax(global const float* logits, int base, int plane) {
  int best = 0;
  for (int c = 1; c < PARTS; ++c)
    if (logits[base + c * plane] > logits[base + best * plane]) best = c;
  return best;
}

// One pixel's logits (at logits[base + c * plane]), its target class k (-1 when invalid), its
// first maximum top (value m) and others = sum over c != top of exp(x_c - m): the softmax's
// denominator is 1 + others, kept apart from the 1 so that log1p and 1 - softmax keep their digits
// where the top class dominates.
typedef struct {
  int base, k, top;
  float m, others;
} Pixel;

inline Pixel pixelAt(global const float* logits, global const float* target, int p, int plane) {
  Pixel px;
  px.base = (p / plane) * PARTS * plane + p % plane;
  px.k = classOf(target[p]);
  px.top = firstMax(logits, px.base, plane);
  px.m = logits[px.base + px.top * plane];
  px.others = 0.0f;
  for (int c = 0; c < PARTS; ++c)
    if (c != px.top) px.others += exp(logits[px.base + c * plane] - px.m);
  return px;
}

// Pixel p's weight: pixelWeight[p] when hasWeight, else 1.
inline float weightAt(global const float* pixelWeight, int hasWeight, int p) {
  return hasWeight ? pixelWeight[p] : 1.0f;
}

kernel void nn_ce_terms(global const float* logits, global const float* target, global const float* pixelWeight,
                        int hasWeight, int pixels, int plane, global float* terms) {
  const int p = get_global_id(0);
  if (p >= pixels) return;
  const Pixel px = pixelAt(logits, target, p, plane);
  // log(sum exp x_c) - x_k = log1p(others) - (x_k - m)
  terms[p] = px.k < 0
                 ? NAN
                 : weightAt(pixelWeight, hasWeight, p) * (log1p(px.others) - (logits[px.base + px.k * plane] - px.m));
}

kernel void nn_ce_backward(global const float* logits, global const float* target, global const float* pixelWeight,
                           int hasWeight, int pixels, int plane, float scale, int accumulate, global float* grad) {
  const int p = get_global_id(0);
  if (p >= pixels) return;
  const Pixel px = pixelAt(logits, target, p, plane);
  const float total = 1.0f + px.others, s = scale * weightAt(pixelWeight, hasWeight, p);
  for (int c = 0; c < PARTS; ++c) {
    const int i = px.base + c * plane;
    float g = exp(logits[i] - px.m) / total;  // softmax_c
    if (c == px.k) g = c == px.top ? -px.others / total : g - 1.0f;
    store(grad, i, px.k < 0 ? 0.0f : s * g, accumulate);
  }
}

// ---- sigmoid cross-entropy on logits --------------------------------------------------------

// The target: the tensor's value when hasTarget, else the constant label.
inline float targetAt(global const float* target, int hasTarget, float label, int i) {
  return hasTarget ? target[i] : label;
}

kernel void nn_bce_terms(global const float* x, global const float* target, int hasTarget, float label, int n,
                         global float* terms) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const float xi = x[i], t = targetAt(target, hasTarget, label, i);
  terms[i] = fmax(xi, 0.0f) - xi * t + log1p(exp(-fabs(xi)));
}

kernel void nn_bce_backward(global const float* x, global const float* target, int hasTarget, float label, int n,
                            float scale, int accumulate, global float* grad) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const float xi = x[i], t = targetAt(target, hasTarget, label, i);
  // sigmoid(x) - t over the common denominator 1 + e, e = exp(-|x|): no cancellation near t
  const float e = exp(-fabs(xi));
  const float g = xi >= 0.0f ? ((1.0f - t) - t * e) / (1.0f + e) : ((1.0f - t) * e - t) / (1.0f + e);
  store(grad, i, scale * g, accumulate);
}

// ---- L2 / L1 distance -----------------------------------------------------------------------

// The mask's weight for element i of an N x C x H x W tensor: the mask has C channels or 1
// (broadcast); 1 without a mask.
inline float maskAt(global const float* mask, int hasMask, int maskChannels, int channels, int plane, int i) {
  if (!hasMask) return 1.0f;
  return maskChannels == channels ? mask[i] : mask[(i / (channels * plane)) * plane + i % plane];
}

kernel void nn_distance_terms(global const float* p, global const float* t, global const float* mask, int hasMask,
                              int maskChannels, int channels, int plane, int n, int l1, global float* terms) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const float d = p[i] - t[i];
  terms[i] = maskAt(mask, hasMask, maskChannels, channels, plane, i) * (l1 ? fabs(d) : d * d);
}

kernel void nn_distance_backward(global const float* p, global const float* t, global const float* mask, int hasMask,
                                 int maskChannels, int channels, int plane, int n, int l1, float scale, int accumulate,
                                 global float* grad) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const float d = p[i] - t[i];
  const float g = l1 ? sign(d) : 2.0f * d;  // sign(0) = 0
  store(grad, i, scale * maskAt(mask, hasMask, maskChannels, channels, plane, i) * g, accumulate);
}

// ---- spatial differences (the gradient loss and spatial smoothness) -------------------------
// On e = u - target (u alone without a target) of an N x C x H x W tensor, the mask 1 channel.

inline float diffBase(global const float* u, global const float* target, int hasTarget, int i) {
  return hasTarget ? u[i] - target[i] : u[i];
}

// tf.image.image_gradients at element i (row y, column x): zero in the last row / column.
inline float diffY(global const float* u, global const float* target, int hasTarget, int i, int y, int h, int w) {
  return y < h - 1 ? diffBase(u, target, hasTarget, i + w) - diffBase(u, target, hasTarget, i) : 0.0f;
}
inline float diffX(global const float* u, global const float* target, int hasTarget, int i, int x, int w) {
  return x < w - 1 ? diffBase(u, target, hasTarget, i + 1) - diffBase(u, target, hasTarget, i) : 0.0f;
}

kernel void nn_spatial_terms(global const float* u, global const float* target, int hasTarget, global const float* mask,
                             int hasMask, int channels, int h, int w, int n, global float* terms) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const int plane = h * w, s = i % plane, y = s / w, x = s % w;
  const float dy = diffY(u, target, hasTarget, i, y, h, w), dx = diffX(u, target, hasTarget, i, x, w);
  terms[i] = maskAt(mask, hasMask, 1, channels, plane, i) * (dy * dy + dx * dx);
}

kernel void nn_spatial_backward(global const float* u, global const float* target, int hasTarget,
                                global const float* mask, int hasMask, int channels, int h, int w, int n, float scale,
                                int accumulate, global float* grad) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const int plane = h * w, s = i % plane, y = s / w, x = s % w;
  // u(i) enters its own differences with -1 and those of the pixels above and left with +1
  const float mi = maskAt(mask, hasMask, 1, channels, plane, i);
  float g = -mi * (diffY(u, target, hasTarget, i, y, h, w) + diffX(u, target, hasTarget, i, x, w));
  if (y > 0) g += maskAt(mask, hasMask, 1, channels, plane, i - w) * diffY(u, target, hasTarget, i - w, y - 1, h, w);
  if (x > 0) g += maskAt(mask, hasMask, 1, channels, plane, i - 1) * diffX(u, target, hasTarget, i - 1, x - 1, w);
  store(grad, i, scale * 2.0f * g, accumulate);
}

// ---- temporal differences of order 1 or 2 over frames ----------------------------------------
// uv: frames blocks of E = N*C*H*W elements (frame-major); the mask frames blocks of N*H*W.
// Term f (0 <= f < frames - order): w_f s_f^2, s_f = sum_k c_k u_(f+k), c = (1, -1) or (1, -2, 1),
// w_f the product of the masks of frames f .. f+order.

inline float stencil(int order, int k) { return order == 1 ? (k == 0 ? 1.0f : -1.0f) : (k == 1 ? -2.0f : 1.0f); }

inline float temporalWeight(global const float* mask, int hasMask, int channels, int plane, int frameElements, int f,
                            int e, int order) {
  if (!hasMask) return 1.0f;
  const int pixel = (e / (channels * plane)) * plane + e % plane, maskFrame = frameElements / channels;
  float w = 1.0f;
  for (int k = 0; k <= order; ++k) w *= mask[(f + k) * maskFrame + pixel];
  return w;
}

inline float temporalDifference(global const float* u, int frameElements, int f, int e, int order) {
  float s = 0.0f;
  for (int k = 0; k <= order; ++k) s += stencil(order, k) * u[(f + k) * frameElements + e];
  return s;
}

kernel void nn_temporal_terms(global const float* u, global const float* mask, int hasMask, int channels, int plane,
                              int frameElements, int frames, int order, global float* terms) {
  const int j = get_global_id(0);
  if (j >= (frames - order) * frameElements) return;
  const int f = j / frameElements, e = j % frameElements;
  const float s = temporalDifference(u, frameElements, f, e, order);
  terms[j] = temporalWeight(mask, hasMask, channels, plane, frameElements, f, e, order) * s * s;
}

kernel void nn_temporal_backward(global const float* u, global const float* mask, int hasMask, int channels, int plane,
                                 int frameElements, int frames, int order, float scale, int accumulate,
                                 global float* grad) {
  const int i = get_global_id(0);
  if (i >= frames * frameElements) return;
  const int frame = i / frameElements, e = i % frameElements;
  float g = 0.0f;
  for (int k = 0; k <= order; ++k) {  // the terms whose stencil reaches this frame at position k
    const int f = frame - k;
    if (f < 0 || f >= frames - order) continue;
    g += stencil(order, k) * temporalWeight(mask, hasMask, channels, plane, frameElements, f, e, order) *
         temporalDifference(u, frameElements, f, e, order);
  }
  store(grad, i, scale * 2.0f * g, accumulate);
}

// ---- the official smoothness mask ------------------------------------------------------------

kernel void nn_part_argmax(global const float* logits, int pixels, int plane, global float* parts) {
  const int p = get_global_id(0);
  if (p < pixels) parts[p] = (float)firstMax(logits, (p / plane) * PARTS * plane + p % plane, plane);
}

inline int wrap(int a, int n) { return ((a % n) + n) % n; }

// 1 where the part is in SMOOTH_PARTS (a bit set) and, for every roll (ry, rx) of the part map
// within EDGE_RADIUS, the rolled map's forward differences at this pixel are <= 0 (their maximum
// over the rolls is 0: the official tf.where(greater) loop).
kernel void nn_smooth_mask(global const float* parts, int h, int w, int pixels, global float* mask) {
  const int p = get_global_id(0);
  if (p >= pixels) return;
  const int plane = h * w, base = (p / plane) * plane, y = (p % plane) / w, x = p % w;
  const float part = parts[p];
  const int k = part >= 0.0f && part < 31.0f && part == floor(part) ? (int)part : -1;
  float maxY = -INFINITY, maxX = -INFINITY;
  for (int ry = -EDGE_RADIUS; ry <= EDGE_RADIUS; ++ry)
    for (int rx = -EDGE_RADIUS; rx <= EDGE_RADIUS; ++rx) {
      // rolled(yy, xx) = parts(yy - ry, xx - rx), wrapping
      const float here = parts[base + wrap(y - ry, h) * w + wrap(x - rx, w)];
      maxY = fmax(maxY, y < h - 1 ? parts[base + wrap(y + 1 - ry, h) * w + wrap(x - rx, w)] - here : 0.0f);
      maxX = fmax(maxX, x < w - 1 ? parts[base + wrap(y - ry, h) * w + wrap(x + 1 - rx, w)] - here : 0.0f);
    }
  mask[p] = k >= 0 && ((SMOOTH_PARTS >> k) & 1) && maxY == 0.0f && maxX == 0.0f ? 1.0f : 0.0f;
}
