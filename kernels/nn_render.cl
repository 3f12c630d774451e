// Differentiable rendering of a texture atlas through per-pixel UVs (host/nn/render.hpp says
// what is computed; host/nn/render.cpp holds the C++ reference). Tensors NCHW: uv N x 2 x H x W,
// part N x 1 x H x W, texture RENDER_CHANNELS x TH x TW, coverage 1 x TH x TW, image
// N x RENDER_CHANNELS x H x W; plane = H W, texPlane = TH TW; one work-item per pixel.
//   nn_render_forward         the bilinear gather, as warp.cl's lookup
//   nn_render_gradient_bound  the largest |dImage| (float bits of non-negative floats order as
//                             the values do: an integer atomic_max, order-free)
//   nn_render_backward        dUV per pixel; dTexture's contributions added in fixed point
//   nn_render_resolve         the fixed-point sums to floats; the accumulators zeroed for the next
#pragma OPENCL FP_CONTRACT OFF

#if !defined(RENDER_CHANNELS) || !defined(BOUND_RUN)
#error "build nn_render.cl with the host's options: -DRENDER_CHANNELS -DBOUND_RUN"
#endif

// A texel's sum stays below 2^FIXED_HEADROOM (pixels x bound x 2^k <= 2^61): each rounded term
// adds at most 1/2 more, far from the 2^63 a signed 64-bit sum holds.
#define FIXED_HEADROOM 61
#define FLT_MAX_BITS 0x7f7fffffu

// A pixel's bilinear footprint: texel k = 0, 1, 2, 3 at corner + (0, 1, texWidth, texWidth + 1),
// weights w (bilinear times coverage a) and their sum (0: four holes).
typedef struct {
  int corner;
  float fx, fy, sum;
  float a[4], w[4];
  int texel[4];
} Footprint;

// Whether the part value is one of 1..parts (a fraction, NaN or anything else is not).
inline int partOf(float value, int parts) {
  const int p = (int)value;
  return value >= 1.0f && value <= (float)parts && (float)p == value ? p : 0;
}

// warp.cl's texelPosition and bilinearCorner, with coverage weights as its lookup.
inline int footprintOf(float u, float v, int p, global const float* coverage, int hasCoverage,
                       constant int* tileOffsets, int tile, int texWidth, Footprint* f) {
  if (p == 0) return 0;
  const float span = (float)(tile - 1);
  const float px = fmin(fmax(u, 0.0f), 1.0f) * span, py = (1.0f - fmin(fmax(v, 0.0f), 1.0f)) * span;
  const int last = tile - 2;
  const int x0 = min((int)px, last), y0 = min((int)py, last);
  f->fx = px - (float)x0;
  f->fy = py - (float)y0;
  f->corner = tileOffsets[p] + y0 * texWidth + x0;
  f->texel[0] = f->corner;
  f->texel[1] = f->corner + 1;
  f->texel[2] = f->corner + texWidth;
  f->texel[3] = f->corner + texWidth + 1;
  for (int k = 0; k < 4; ++k) f->a[k] = hasCoverage ? coverage[f->texel[k]] : 1.0f;
  const float gx = 1.0f - f->fx, gy = 1.0f - f->fy;
  f->w[0] = gx * gy * f->a[0];
  f->w[1] = f->fx * gy * f->a[1];
  f->w[2] = gx * f->fy * f->a[2];
  f->w[3] = f->fx * f->fy * f->a[3];
  f->sum = f->w[0] + f->w[1] + f->w[2] + f->w[3];
  return f->sum > 0.0f;
}

// One channel of the blend (warp.cl's order of operations).
inline float blend(global const float* channel, const Footprint* f) {
  const float s = f->w[0] * channel[f->texel[0]] + f->w[1] * channel[f->texel[1]] + f->w[2] * channel[f->texel[2]] +
                  f->w[3] * channel[f->texel[3]];
  return s / f->sum;
}

#define RENDER_INPUTS                                                                                          \
  global const float *uv, global const float *part, global const float *texture, global const float *coverage, \
      int hasCoverage, constant int *tileOffsets, int parts, int tile, int texWidth, int texPlane, int plane,  \
      int pixels, float4 background

// The footprint of pixel i (image n, position q), or 0 where the background shows.
#define PIXEL_FOOTPRINT(i, n, q, f)                                       \
  const int n = i / plane, q = i % plane;                                 \
  const float u = uv[2 * n * plane + q], v = uv[(2 * n + 1) * plane + q]; \
  Footprint f;                                                            \
  const int hit = footprintOf(u, v, partOf(part[i], parts), coverage, hasCoverage, tileOffsets, tile, texWidth, &f)

kernel void nn_render_forward(RENDER_INPUTS, global float* image) {
  const int i = get_global_id(0);
  if (i >= pixels) return;
  PIXEL_FOOTPRINT(i, n, q, f);
  const float bg[4] = {background.x, background.y, background.z, background.w};
  for (int c = 0; c < RENDER_CHANNELS; ++c)
    image[(RENDER_CHANNELS * n + c) * plane + q] = hit ? blend(texture + c * texPlane, &f) : bg[c];
}

kernel void nn_render_gradient_bound(global const float* dImage, int count, volatile global uint* bound) {
  const int begin = get_global_id(0) * BOUND_RUN, end = min(begin + BOUND_RUN, count);
  uint m = 0;
  for (int i = begin; i < end; ++i) m = max(m, min(as_uint(fabs(dImage[i])), FLT_MAX_BITS));
  if (m) atomic_max(bound, m);
}

// The fixed-point exponent k of this backward: pixels x bound < 2^(eb + ep) <= 2^61 / 2^k.
inline int fixedExponent(global const uint* bound, int pixels) {
  int eb, ep;
  frexp(as_float(bound[0]), &eb);
  frexp((float)pixels, &ep);
  return FIXED_HEADROOM - eb - ep;
}

// acc[0], acc[1]: the low and high words of a signed 64-bit sum (two's complement: adding the
// words with the low word's carry is addition modulo 2^64).
inline void addFixed(volatile global uint* acc, long q) {
  if (q == 0) return;
  const uint lo = (uint)q, hi = (uint)((ulong)q >> 32);
  const uint old = atomic_add(acc, lo);
  const uint high = hi + (old + lo < old ? 1u : 0u);  // the low word wrapped: carry
  if (high) atomic_add(acc + 1, high);
}

kernel void nn_render_backward(RENDER_INPUTS, global const float* dImage, global const uint* bound, global float* dUv,
                               volatile global uint* acc) {
  const int i = get_global_id(0);
  if (i >= pixels) return;
  PIXEL_FOOTPRINT(i, n, q, f);
  global float* du = dUv + 2 * n * plane + q;
  if (!hit) {
    du[0] = 0.0f;
    du[plane] = 0.0f;
    return;
  }
  const int k = fixedExponent(bound, pixels);
  // e[t] = a_t sum_c g_c (c_t - out_c) / sum: d loss / d w_t through the normalised blend.
  float e[4] = {0.0f, 0.0f, 0.0f, 0.0f};
  for (int c = 0; c < RENDER_CHANNELS; ++c) {
    global const float* channel = texture + c * texPlane;
    const float g = dImage[(RENDER_CHANNELS * n + c) * plane + q];
    const float out = blend(channel, &f);
    for (int t = 0; t < 4; ++t) {
      e[t] += g * (channel[f.texel[t]] - out);
      addFixed(acc + 2 * (c * texPlane + f.texel[t]), convert_long_rte(ldexp(g * (f.w[t] / f.sum), k)));
    }
  }
  for (int t = 0; t < 4; ++t) e[t] *= f.a[t] / f.sum;
  const float dfx = (1.0f - f.fy) * (e[1] - e[0]) + f.fy * (e[3] - e[2]);
  const float dfy = (1.0f - f.fx) * (e[2] - e[0]) + f.fx * (e[3] - e[1]);
  const float span = (float)(tile - 1);
  du[0] = u >= 0.0f && u <= 1.0f ? dfx * span : 0.0f;
  du[plane] = v >= 0.0f && v <= 1.0f ? -dfy * span : 0.0f;
}

kernel void nn_render_resolve(global uint* acc, global const uint* bound, int pixels, int values, int accumulate,
                              global float* dTexture) {
  const int i = get_global_id(0);
  if (i >= values) return;
  const long q = (long)(((ulong)acc[2 * i + 1] << 32) | acc[2 * i]);
  const float d = ldexp((float)q, -fixedExponent(bound, pixels));
  dTexture[i] = accumulate ? dTexture[i] + d : d;
  acc[2 * i] = 0u;
  acc[2 * i + 1] = 0u;
}
