// Warps between an image and a texture atlas (DESIGN §2).
//   gather: texture -> image, I'(x) = T(P(x)), bilinear or nearest, clamped to the part's tile.
//   splat:  image -> texture, T(u) = sum w I / sum w over the pixels that land near u, plus the
//           coverage (alpha 1 where a texel received weight, 0 for a hole).
// Reference implementations: host/warp/warp_reference.cpp. Host side: host/warp/warp.cpp.
//
// Images and textures are float4 (B, G, R, A) in [0,1], row-major, x contiguous. A UV map is a
// uchar part (0 = no UV) and a float2 (U, V) per pixel. Part p sits in tile row (p-1) % tileRows,
// tile column (p-1) / tileRows; texel column = U (tile-1), texel row = (1 - V) (tile-1).
//
// Determinism: splatting adds many pixels into one texel. PoCL 3.1 has no float atomics, and
// float sums in arrival order would differ run to run anyway, so sums are kept in 64-bit fixed
// point (2^31 per unit) built from two 32-bit atomics (low word, then a carry into the high
// word). Integer addition is order-free: the same bits on every run.
#pragma OPENCL FP_CONTRACT OFF

#define SAMPLE_BILINEAR 0
#define SAMPLE_NEAREST 1   // nearest texel, rounded
#define SAMPLE_TRUNCATE 2  // the official code's int() of the texel position (--compat)

#define FIXED_ONE 2147483648.0f  // 2^31

inline int tileOffset(int part, int tile, int tileRows, int texWidth) {
  const int p = part - 1;
  return (p % tileRows) * tile * texWidth + (p / tileRows) * tile;
}

// Continuous texel position of (U, V) inside its tile.
inline float2 texelPosition(float2 uv, int tile) {
  const float span = (float)(tile - 1);
  return (float2)(clamp(uv.x, 0.0f, 1.0f) * span, (1.0f - clamp(uv.y, 0.0f, 1.0f)) * span);
}

inline int2 nearestTexel(float2 pos, int tile, int mode) {
  int2 t = mode == SAMPLE_TRUNCATE ? convert_int2_rtz(pos) : convert_int2_rtz(floor(pos + 0.5f));
  return clamp(t, 0, tile - 1);
}

// Top-left texel of the bilinear footprint (kept one texel inside the tile) and the weights.
inline int2 bilinearCorner(float2 pos, int tile, float2* frac) {
  int2 t = clamp(convert_int2_rtz(floor(pos)), 0, max(tile - 2, 0));
  *frac = pos - convert_float2(t);
  return t;
}

kernel void gather(global const uchar* part, global const float2* uv, global const float4* texture,
                   global const float4* background, int backgroundIsImage, float4 backgroundColor,
                   int pixels, int tile, int tileRows, int texWidth, int mode, global float4* out) {
  const int i = get_global_id(0);
  if (i >= pixels) return;
  const float4 bg = backgroundIsImage ? background[i] : backgroundColor;
  const int p = part[i];
  if (p == 0) {
    out[i] = bg;
    return;
  }
  global const float4* t = texture + tileOffset(p, tile, tileRows, texWidth);
  const float2 pos = texelPosition(uv[i], tile);
  if (mode != SAMPLE_BILINEAR) {
    const int2 n = nearestTexel(pos, tile, mode);
    const float4 c = t[n.y * texWidth + n.x];
    out[i] = c.w > 0.0f ? (float4)(c.xyz, 1.0f) : bg;  // a hole shows the background
    return;
  }
  float2 f;
  const int2 c0 = bilinearCorner(pos, tile, &f);
  const int dx = tile > 1 ? 1 : 0, dy = tile > 1 ? texWidth : 0;
  global const float4* q = t + c0.y * texWidth + c0.x;
  const float4 c00 = q[0], c10 = q[dx], c01 = q[dy], c11 = q[dy + dx];
  // Weights times coverage: holes take no part, the rest is renormalised.
  const float w00 = (1.0f - f.x) * (1.0f - f.y) * c00.w, w10 = f.x * (1.0f - f.y) * c10.w;
  const float w01 = (1.0f - f.x) * f.y * c01.w, w11 = f.x * f.y * c11.w;
  const float w = w00 + w10 + w01 + w11;
  if (w <= 0.0f) {
    out[i] = bg;
    return;
  }
  const float3 sum = w00 * c00.xyz + w10 * c10.xyz + w01 * c01.xyz + w11 * c11.xyz;
  out[i] = (float4)(sum / w, 1.0f);
}

// ---------------------------------------------------------------------------- splat

// acc holds 8 uints per texel: (B, G, R, weight) x (low word, high word).
inline void addFixed(volatile global uint* lohi, float value) {
  const uint q = convert_uint_sat_rte(value * FIXED_ONE);
  const uint old = atomic_add(lohi, q);
  if (old + q < old) atomic_inc(lohi + 1);  // the low word wrapped: carry
}

inline void addSample(volatile global uint* acc, float4 c, float w) {
  addFixed(acc + 0, w * c.x);
  addFixed(acc + 2, w * c.y);
  addFixed(acc + 4, w * c.z);
  addFixed(acc + 6, w);
}

kernel void splat_accumulate(global const uchar* part, global const float2* uv, global const float4* image,
                             int pixels, int tile, int tileRows, int texWidth, int mode,
                             volatile global uint* acc) {
  const int i = get_global_id(0);
  if (i >= pixels) return;
  const int p = part[i];
  if (p == 0) return;
  const int base = tileOffset(p, tile, tileRows, texWidth);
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

inline float fixedValue(global const uint* lohi) {
  return (float)lohi[1] * 2.0f + (float)lohi[0] * (1.0f / FIXED_ONE);
}

// A texel is covered when it received at least minWeight (a fraction of one pixel's weight):
// below that its colour would rest on pixels almost a texel away.
kernel void splat_resolve(global const uint* acc, int texels, float minWeight, global float4* texture) {
  const int t = get_global_id(0);
  if (t >= texels) return;
  global const uint* a = acc + 8 * t;
  const float w = fixedValue(a + 6);
  if (w < minWeight) {
    texture[t] = (float4)(0.0f);
    return;
  }
  texture[t] = (float4)(fixedValue(a) / w, fixedValue(a + 2) / w, fixedValue(a + 4) / w, 1.0f);
}

// --compat: the official code's scatter, where the last pixel in row-major order wins. As a
// gather: each texel keeps the largest pixel index that lands on it, then copies that pixel.
kernel void splat_last_accumulate(global const uchar* part, global const float2* uv, int pixels, int tile,
                                  int tileRows, int texWidth, volatile global int* winner) {
  const int i = get_global_id(0);
  if (i >= pixels) return;
  const int p = part[i];
  if (p == 0) return;
  const int2 n = nearestTexel(texelPosition(uv[i], tile), tile, SAMPLE_TRUNCATE);
  atomic_max(winner + tileOffset(p, tile, tileRows, texWidth) + n.y * texWidth + n.x, i + 1);
}

kernel void splat_last_resolve(global const int* winner, global const float4* image, int texels,
                               global float4* texture) {
  const int t = get_global_id(0);
  if (t >= texels) return;
  const int w = winner[t];
  texture[t] = w > 0 ? (float4)(image[w - 1].xyz, 1.0f) : (float4)(0.0f);
}
