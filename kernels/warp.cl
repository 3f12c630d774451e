// Warps between an image and a texture atlas (docs/ARCHITECTURE.md, "Data conventions").
//   gather: texture -> image, I'(x) = T(P(x)), bilinear or nearest, clamped to the part's tile.
//   splat:  image -> texture, T(u) = sum w I / sum w over the pixels that land near u, plus the
//           coverage (alpha 1 where a texel received weight, 0 for a hole).
// Reference implementations: host/warp/warp_reference.cpp. Host side: host/warp/warp.cpp.
//
// Images and textures are float4 (B, G, R, A) in [0,1], row-major, x contiguous. A UV map is a
// uchar part (0 = no UV) and a float2 (U, V) per pixel. tileOffsets[p] is the index of the
// top-left texel of part p's tile (the host computes it from the atlas layout); inside the tile,
// texel column = U (tile-1), texel row = (1 - V) (tile-1).
//
// Determinism: splatting adds many pixels into one texel. PoCL 3.1 has no float atomics, and
// float sums in arrival order would differ run to run anyway, so sums are kept in 64-bit fixed
// point (2^31 per unit) built from two 32-bit atomics (low word, then a carry into the high
// word). Integer addition is order-free: the same bits on every run.
#pragma OPENCL FP_CONTRACT OFF

// Constants shared with the host are defined there, once, and passed as -D build options
// (warpBuildOptions() in host/warp/warp.cpp):
//   SAMPLE_BILINEAR, SAMPLE_NEAREST, SAMPLE_TRUNCATE   the Sampling modes: bilinear; nearest
//                    texel, rounded; the official code's int() of the texel position (--compat)
//   GATHER_RUN       pixels per work-item of gather
//   GATHER_REPEAT    1, but in the test hook TUV_TEST_SLOW_GATHER
#if !defined(SAMPLE_BILINEAR) || !defined(SAMPLE_NEAREST) || !defined(SAMPLE_TRUNCATE) || !defined(GATHER_RUN) || \
    !defined(GATHER_REPEAT)
#error \
    "build warp.cl with the host's options: -DSAMPLE_BILINEAR -DSAMPLE_NEAREST -DSAMPLE_TRUNCATE -DGATHER_RUN -DGATHER_REPEAT"
#endif

#define FIXED_ONE 2147483648.0f  // 2^31

// Speed on PoCL: floor(), convert_int2_rtz() and clamp() on vectors compile to slow library
// calls; positions are never negative (U, V are clamped first, with fmin/fmax, which also turn
// a NaN into 0), so a plain (int) cast is the floor. This made gather 1.6x faster.

// Continuous texel position of (U, V) inside its tile.
inline float2 texelPosition(float2 uv, int tile) {
  const float span = (float)(tile - 1);
  return (float2)(fmin(fmax(uv.x, 0.0f), 1.0f) * span, (1.0f - fmin(fmax(uv.y, 0.0f), 1.0f)) * span);
}

inline int2 nearestTexel(float2 pos, int tile, int mode) {
  const float r = mode == SAMPLE_TRUNCATE ? 0.0f : 0.5f;
  return (int2)(min((int)(pos.x + r), tile - 1), min((int)(pos.y + r), tile - 1));
}

// Top-left texel of the bilinear footprint (kept one texel inside the tile) and the weights.
inline int2 bilinearCorner(float2 pos, int tile, float2* frac) {
  const int last = max(tile - 2, 0);
  const int2 t = (int2)(min((int)pos.x, last), min((int)pos.y, last));
  *frac = (float2)(pos.x - (float)t.x, pos.y - (float)t.y);
  return t;
}

// One texture lookup at texel position (px, py) of the tile starting at t. A hole (alpha 0)
// takes no part in the bilinear blend; where all four texels are holes, the background shows.
inline float4 lookup(global const float4* t, float px, float py, int tile, int texWidth, int mode, float4 bg) {
  if (mode != SAMPLE_BILINEAR) {
    const int2 n = nearestTexel((float2)(px, py), tile, mode);
    const float4 c = t[n.y * texWidth + n.x];
    return c.w > 0.0f ? (float4)(c.xyz, 1.0f) : bg;
  }
  float2 f;
  const int2 c0 = bilinearCorner((float2)(px, py), tile, &f);
  const int dx = tile > 1 ? 1 : 0, dy = tile > 1 ? texWidth : 0;
  global const float4* q = t + c0.y * texWidth + c0.x;
  const float4 c00 = q[0], c10 = q[dx], c01 = q[dy], c11 = q[dy + dx];
  // Weights times coverage: holes take no part, the rest is renormalised.
  const float w00 = (1.0f - f.x) * (1.0f - f.y) * c00.w, w10 = f.x * (1.0f - f.y) * c10.w;
  const float w01 = (1.0f - f.x) * f.y * c01.w, w11 = f.x * f.y * c11.w;
  const float w = w00 + w10 + w01 + w11;
  if (w <= 0.0f) return bg;
  float4 c = (w00 * c00 + w10 * c10 + w01 * c01 + w11 * c11) / w;
  c.w = 1.0f;
  return c;
}

// Each work-item renders GATHER_RUN consecutive pixels, their texel positions computed as
// float8 vectors. PoCL's own vectoriser (one lane per work-item) gives up on kernels that load
// or store float4 pixels, so the vector arithmetic is written out; it made gather 1.5x faster
// on a 2-core Xeon. On a GPU it is simply GATHER_RUN pixels per thread.
#if GATHER_RUN != 8
#error "gather's vector code (vload16 of (U, V) pairs) takes 8 pixels a work-item"
#endif

kernel void gather(global const uchar* part, global const float* uv, global const float4* texture,
                   constant int* tileOffsets, global const float4* background, int backgroundIsImage,
                   float4 backgroundColor, int pixels, int tile, int texWidth, int mode, global float4* out) {
  const int i0 = get_global_id(0) * GATHER_RUN;
  if (i0 >= pixels) return;
  const int n = min(GATHER_RUN, pixels - i0);
  float px[GATHER_RUN], py[GATHER_RUN];
  if (n == GATHER_RUN) {
    const float span = (float)(tile - 1);
    const float16 uv8 = vload16(0, uv + 2 * i0);  // (U, V) x 8
    vstore8(fmin(fmax(uv8.even, 0.0f), 1.0f) * span, 0, px);
    vstore8((1.0f - fmin(fmax(uv8.odd, 0.0f), 1.0f)) * span, 0, py);
  } else {
    for (int k = 0; k < n; ++k) {
      const float2 pos = texelPosition(vload2(i0 + k, uv), tile);
      px[k] = pos.x;
      py[k] = pos.y;
    }
  }
  // GATHER_REPEAT > 1 only in the test hook TUV_TEST_SLOW_GATHER (a deliberately slowed kernel
  // for tuv bench --compare): the same lookups made that many times.
  for (int r = 0; r < GATHER_REPEAT; ++r)
    for (int k = 0; k < n; ++k) {
      const int i = i0 + k;
      const float4 bg = backgroundIsImage ? background[i] : backgroundColor;
      const int p = part[i];
      out[i] = p == 0 ? bg : lookup(texture + tileOffsets[p], px[k], py[k], tile, texWidth, mode, bg);
    }
}

// ---------------------------------------------------------------------------- splat

// acc holds 8 uints per texel: (B, G, R, weight) x (low word, high word).
inline void addFixed(volatile global uint* lohi, float value) {
  // Rounded to nearest. A single sample is in [0, 1] (a weight times a colour); partial sums
  // (uvopt.cl) may exceed 1, so the 64-bit quantity is split into its two words.
  // (convert_*_sat_rte is a slow library call on PoCL.)
  const ulong q = (ulong)(fmax(value, 0.0f) * FIXED_ONE + 0.5f);
  const uint lo = (uint)q, hi = (uint)(q >> 32);
  const uint old = atomic_add(lohi, lo);
  const uint carry = old + lo < old ? 1u : 0u;  // the low word wrapped
  if (hi + carry) atomic_add(lohi + 1, hi + carry);
}

inline void addSample(volatile global uint* acc, float4 c, float w) {
  addFixed(acc + 0, w * c.x);
  addFixed(acc + 2, w * c.y);
  addFixed(acc + 4, w * c.z);
  addFixed(acc + 6, w);
}

kernel void splat_accumulate(global const uchar* part, global const float2* uv, global const float4* image,
                             constant int* tileOffsets, int pixels, int tile, int texWidth, int mode,
                             volatile global uint* acc) {
  const int i = get_global_id(0);
  if (i >= pixels) return;
  const int p = part[i];
  if (p == 0) return;
  const int base = tileOffsets[p];
  const float2 pos = texelPosition(uv[i], tile);
  const float4 c = image[i];
  if (mode != SAMPLE_BILINEAR) {
    const int2 n = nearestTexel(pos, tile, mode);
    addSample(acc + 8 * (base + n.y * texWidth + n.x), c, 1.0f);
    return;
  }
  float2 f;
  const int2 c0 = bilinearCorner(pos, tile, &f);
  const int dx = tile > 1 ? 1 : 0, dy = tile > 1 ? texWidth : 0;
  const int t = base + c0.y * texWidth + c0.x;
  addSample(acc + 8 * t, c, (1.0f - f.x) * (1.0f - f.y));
  addSample(acc + 8 * (t + dx), c, f.x * (1.0f - f.y));
  addSample(acc + 8 * (t + dy), c, (1.0f - f.x) * f.y);
  addSample(acc + 8 * (t + dy + dx), c, f.x * f.y);
}

inline float fixedValue(global uint* lohi) { return (float)lohi[1] * 2.0f + (float)lohi[0] * (1.0f / FIXED_ONE); }

// A texel is covered when it received at least minWeight (a fraction of one pixel's weight):
// below that its colour would rest on pixels almost a texel away. The accumulators are zeroed
// on the way out, ready for the next splat, which saves a separate clearing pass.
kernel void splat_resolve(global uint* acc, int texels, float minWeight, global float4* texture) {
  const int t = get_global_id(0);
  if (t >= texels) return;
  global uint* a = acc + 8 * t;
  const float w = fixedValue(a + 6);
  const float b = fixedValue(a), g = fixedValue(a + 2), r = fixedValue(a + 4);
  vstore8((uint8)(0), 0, a);
  if (w < minWeight) {
    texture[t] = (float4)(0.0f);
    return;
  }
  texture[t] = (float4)(b / w, g / w, r / w, 1.0f);
}

// --compat: the official code's scatter, where the last pixel in row-major order wins. As a
// gather: each texel keeps the largest pixel index that lands on it, then copies that pixel.
kernel void splat_last_accumulate(global const uchar* part, global const float2* uv, constant int* tileOffsets,
                                  int pixels, int tile, int texWidth, volatile global int* winner) {
  const int i = get_global_id(0);
  if (i >= pixels) return;
  const int p = part[i];
  if (p == 0) return;
  const int2 n = nearestTexel(texelPosition(uv[i], tile), tile, SAMPLE_TRUNCATE);
  atomic_max(winner + tileOffsets[p] + n.y * texWidth + n.x, i + 1);
}

kernel void splat_last_resolve(global const int* winner, global const float4* image, int texels,
                               global float4* texture) {
  const int t = get_global_id(0);
  if (t >= texels) return;
  const int w = winner[t];
  texture[t] = w > 0 ? (float4)(image[w - 1].xyz, 1.0f) : (float4)(0.0f);
}
