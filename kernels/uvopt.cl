// UV optimization (paper §4.2; P^o): the objective of host/optimize/objective.hpp, its
// analytic gradient, and the update. Unknowns: each foreground pixel's texel position
// p = (X, Y) inside its part's tile (float2); parts stay fixed. One step:
//   uvopt_splat      N(t) += w I, D(t) += w        (fixed point, as the warp splat); for a frame
//                    that covers a small part of the atlas it also lists the texels it touched
//   uvopt_texture    T(t) = N / D, stored with D   (and both kinds of accumulators zeroed), over
//                    the atlas or (uvopt_texture_listed) over the listed texels
//   uvopt_residual   R(x) = sum_t w T, r = R - I;  S(t) += w R   (fixed point)
//                    the adjoint G(t) = sum w r = S(t) - N(t) = S - T D is read straight from S
//                    by the gradient; splatting R, which is never negative, instead of the signed
//                    r halves the atomics.
//   uvopt_gradient   dL/dp: the lookup and texture paths of the image term, the stencils of
//                    the smoothness terms (a gather: 13 points around each pixel)
//   uvopt_adam / uvopt_descend   the update, kept inside the tile
//   uvopt_loss       the terms, summed per work-group (host adds the groups in order)
// Reference: host/optimize/objective.cpp. Sums are deterministic (integer atomics, fixed
// reduction order), so a run gives the same bits every time on a device.
#include "warp.cl"


// Bilinear footprint at texel position p: the top-left texel (in-tile), fractions.
inline int2 footprintAt(float2 p, int tile, float2* f) {
  const float last = (float)(tile - 1);
  const float2 q = (float2)(fmin(fmax(p.x, 0.0f), last), fmin(fmax(p.y, 0.0f), last));
  return bilinearCorner(q, tile, f);
}

// Neighbouring pixels share texels (their footprints overlap, and several pixels fall on one
// texel where the map shrinks): each work-item takes SPLAT_RUN consecutive pixels and sums
// their contributions per texel in a small private cache before the atomics, which cuts them
// by half or more. The grouping is fixed, so the sums are still the same bits on every run.
#define SPLAT_RUN 8
#define CACHE 8

typedef struct {
  int texel[CACHE];
  float4 sum[CACHE];  // (B, G, R, weight) or (R, G, B, unused) sums
  int used;
} TexelCache;

inline void flushCache(TexelCache* c, volatile global uint* acc, int stride, int quantities) {
  for (int e = 0; e < c->used; ++e) {
    volatile global uint* a = acc + stride * c->texel[e];
    addFixed(a + 0, c->sum[e].x);
    addFixed(a + 2, c->sum[e].y);
    addFixed(a + 4, c->sum[e].z);
    if (quantities == 4) addFixed(a + 6, c->sum[e].w);
  }
  c->used = 0;
}

inline void cacheAdd(TexelCache* c, int texel, float4 value, volatile global uint* acc, int stride, int quantities) {
  for (int e = 0; e < c->used; ++e)
    if (c->texel[e] == texel) {
      c->sum[e] += value;
      return;
    }
  if (c->used == CACHE) flushCache(c, acc, stride, quantities);
  c->texel[c->used] = texel;
  c->sum[c->used] = value;
  ++c->used;
}

// The splat also lists the texels it touches (list[0] = how many, then their indices; touched[t]
// marks a listed texel), so that the texture pass visits those alone: a 256x256 frame touches a
// few tens of thousands of an atlas's 960,000 texels. A work-item claims its new texels, the
// work-group reserves room for all of them with one global atomic (one counter for every
// claim would serialise the splat). The order of the list varies from run to run; what is
// computed per texel does not depend on it.
inline void claimTexel(volatile global uint* touched, int t, int* claimed, int* n) {
  if (touched[t] == 0u && atomic_xchg(touched + t, 1u) == 0u) claimed[(*n)++] = t;
}

kernel void uvopt_splat(global const uchar* part, global const float2* pos, global const float4* image,
                        constant int* tileOffsets, int pixels, int tile, int texWidth, volatile global uint* acc,
                        int listing, volatile global uint* touched, volatile global uint* list) {
  local uint groupCount, groupBase;
  if (get_local_id(0) == 0) groupCount = 0;
  barrier(CLK_LOCAL_MEM_FENCE);
  const int i0 = get_global_id(0) * SPLAT_RUN;
  TexelCache cache;
  cache.used = 0;
  int claimed[4 * SPLAT_RUN];
  int n = 0;
  for (int i = i0; i < min(i0 + SPLAT_RUN, pixels); ++i) {
    const int k = part[i];
    if (k == 0) continue;
    float2 f;
    const int2 c0 = footprintAt(pos[i], tile, &f);
    const int t = tileOffsets[k] + c0.y * texWidth + c0.x;
    const float4 c = (float4)(image[i].xyz, 1.0f);  // colour and the weight's own 1
    if (listing) {
      claimTexel(touched, t, claimed, &n);
      claimTexel(touched, t + 1, claimed, &n);
      claimTexel(touched, t + texWidth, claimed, &n);
      claimTexel(touched, t + texWidth + 1, claimed, &n);
    }
    cacheAdd(&cache, t, (1.0f - f.x) * (1.0f - f.y) * c, acc, 8, 4);
    cacheAdd(&cache, t + 1, f.x * (1.0f - f.y) * c, acc, 8, 4);
    cacheAdd(&cache, t + texWidth, (1.0f - f.x) * f.y * c, acc, 8, 4);
    cacheAdd(&cache, t + texWidth + 1, f.x * f.y * c, acc, 8, 4);
  }
  flushCache(&cache, acc, 8, 4);
  if (!listing) return;  // uniform over the launch: no work-group is left at the barriers
  const uint mine = n > 0 ? atomic_add(&groupCount, (uint)n) : 0u;
  barrier(CLK_LOCAL_MEM_FENCE);
  if (get_local_id(0) == 0) groupBase = groupCount > 0 ? atomic_add(list, groupCount) : 0u;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int j = 0; j < n; ++j) list[1 + groupBase + mine + j] = (uint)claimed[j];
}

// texture[t] = (T.b, T.g, T.r, D); the accumulators of this step's texture and of the residual
// splat that follows are zeroed.
inline void resolveTexel(global uint* acc, global uint* adj, global float4* texture, int t) {
  global uint* a = acc + 8 * t;
  const float d = fixedValue(a + 6);
  const float4 n = (float4)(fixedValue(a), fixedValue(a + 2), fixedValue(a + 4), 0.0f);
  vstore8((uint8)(0), 0, a);
  vstore4((uint4)(0), 0, adj + 6 * t);
  vstore2((uint2)(0), 0, adj + 6 * t + 4);
  texture[t] = d > 0.0f ? (float4)(n.xyz / d, d) : (float4)(0.0f);
}

// Over the whole atlas, where the frame covers much of it.
kernel void uvopt_texture(global uint* acc, global uint* adj, int texels, global float4* texture) {
  const int t = get_global_id(0);
  if (t < texels) resolveTexel(acc, adj, texture, t);
}

// Over the texels the splat listed (a frame that covers little of the atlas), their marks
// cleared. Texels not listed hold stale values that nothing reads: every texel a pixel's lookup
// reads is listed.
kernel void uvopt_texture_listed(global uint* acc, global uint* adj, global uint* touched,
                                 global const uint* list, global float4* texture) {
  const uint k = get_global_id(0);
  if (k >= list[0]) return;
  const int t = (int)list[1 + k];
  touched[t] = 0u;
  resolveTexel(acc, adj, texture, t);
}

// G(t) = S(t) - T D.
inline float3 adjointAt(global uint* adj, float4 T, int t) {
  global uint* a = adj + 6 * t;
  return (float3)(fixedValue(a), fixedValue(a + 2), fixedValue(a + 4)) - T.xyz * T.w;
}


kernel void uvopt_residual(global const uchar* part, global const float2* pos, global const float4* image,
                           global const float4* texture, constant int* tileOffsets, int pixels, int tile,
                           int texWidth, global float4* residual, volatile global uint* adj) {
  const int i0 = get_global_id(0) * SPLAT_RUN;
  TexelCache cache;
  cache.used = 0;
  for (int i = i0; i < min(i0 + SPLAT_RUN, pixels); ++i) {
    const int k = part[i];
    if (k == 0) {
      residual[i] = (float4)(0.0f);
      continue;
    }
    float2 f;
    const int2 c0 = footprintAt(pos[i], tile, &f);
    const int t = tileOffsets[k] + c0.y * texWidth + c0.x;
    const float w00 = (1.0f - f.x) * (1.0f - f.y), w10 = f.x * (1.0f - f.y), w01 = (1.0f - f.x) * f.y, w11 = f.x * f.y;
    const float4 rebuilt = (float4)(w00 * texture[t].xyz + w10 * texture[t + 1].xyz + w01 * texture[t + texWidth].xyz +
                                        w11 * texture[t + texWidth + 1].xyz,
                                    0.0f);
    residual[i] = (float4)(rebuilt.xyz - image[i].xyz, 0.0f);
    cacheAdd(&cache, t, w00 * rebuilt, adj, 6, 3);
    cacheAdd(&cache, t + 1, w10 * rebuilt, adj, 6, 3);
    cacheAdd(&cache, t + texWidth, w01 * rebuilt, adj, 6, 3);
    cacheAdd(&cache, t + texWidth + 1, w11 * rebuilt, adj, 6, 3);
  }
  flushCache(&cache, adj, 6, 3);
}

// ------------------------------------------------------------------- smoothness stencils

// The smoothness terms' weights, already divided by their pair / triple / quad counts.
typedef struct {
  float k1x, k1y;   // first order, per direction
  float k2x, k2y;   // p_xx, p_yy
  float k2xy;       // p_xy (counted twice)
} Smoothness;

inline bool same(global const uchar* part, int w, int h, int x, int y, int k) {
  return x >= 0 && y >= 0 && x < w && y < h && part[y * w + x] == k;
}

inline float2 P(global const float2* pos, int w, int x, int y) { return pos[y * w + x]; }

// Second difference centred at (x, y) along (dx, dy), or 0 when the triple is not one part.
inline float2 second(global const uchar* part, global const float2* pos, int w, int h, int x, int y, int dx, int dy,
                     int k, bool* ok) {
  *ok = same(part, w, h, x, y, k) && same(part, w, h, x - dx, y - dy, k) && same(part, w, h, x + dx, y + dy, k);
  return *ok ? P(pos, w, x - dx, y - dy) - 2.0f * P(pos, w, x, y) + P(pos, w, x + dx, y + dy) : (float2)(0.0f);
}

// Mixed difference of the quad with top-left (x, y).
inline float2 mixed(global const uchar* part, global const float2* pos, int w, int h, int x, int y, int k, bool* ok) {
  *ok = same(part, w, h, x, y, k) && same(part, w, h, x + 1, y, k) && same(part, w, h, x, y + 1, k) &&
        same(part, w, h, x + 1, y + 1, k);
  return *ok ? P(pos, w, x + 1, y + 1) - P(pos, w, x + 1, y) - P(pos, w, x, y + 1) + P(pos, w, x, y) : (float2)(0.0f);
}

kernel void uvopt_gradient(global const uchar* part, global const float2* pos, global const float4* image,
                           global const float4* residual, global const float4* texture, global uint* adj,
                           constant int* tileOffsets, int width, int height, int tile, int texWidth, float cImage,
                           Smoothness s, global float2* grad) {
  const int i = get_global_id(0);
  if (i >= width * height) return;
  const int k = part[i];
  if (k == 0) {
    grad[i] = (float2)(0.0f);
    return;
  }
  const int x = i % width, y = i / width;
  float2 g = (float2)(0.0f);
  if (cImage != 0.0f) {
    float2 f;
    const int2 c0 = footprintAt(pos[i], tile, &f);
    const int t0 = tileOffsets[k] + c0.y * texWidth + c0.x;
    const int ts[4] = {t0, t0 + 1, t0 + texWidth, t0 + texWidth + 1};
    const float dwdx[4] = {-(1.0f - f.y), 1.0f - f.y, -f.y, f.y};
    const float dwdy[4] = {-(1.0f - f.x), -f.x, 1.0f - f.x, f.x};
    const float3 r = residual[i].xyz, I = image[i].xyz;
    for (int n = 0; n < 4; ++n) {
      const float4 T = texture[ts[n]];
      // Lookup path, then texture path (moving p(x) moves T(t) by dw (I - T) / D).
      float sn = dot(r, T.xyz);
      if (T.w > 0.0f) sn += dot(adjointAt(adj, T, ts[n]), I - T.xyz) / T.w;
      g += (float2)(dwdx[n], dwdy[n]) * sn;
    }
    g *= 2.0f * cImage;
  }
  const float2 p = pos[i];
  bool ok;
  // First order: pairs (x - e, x) and (x, x + e).
  if (same(part, width, height, x + 1, y, k)) g -= 2.0f * s.k1x * (P(pos, width, x + 1, y) - p);
  if (same(part, width, height, x - 1, y, k)) g += 2.0f * s.k1x * (p - P(pos, width, x - 1, y));
  if (same(part, width, height, x, y + 1, k)) g -= 2.0f * s.k1y * (P(pos, width, x, y + 1) - p);
  if (same(part, width, height, x, y - 1, k)) g += 2.0f * s.k1y * (p - P(pos, width, x, y - 1));
  // Second order along x and y: the triples centred at x - e, x, x + e.
  float2 d;
  d = second(part, pos, width, height, x + 1, y, 1, 0, k, &ok);
  if (ok) g += 2.0f * s.k2x * d;
  d = second(part, pos, width, height, x, y, 1, 0, k, &ok);
  if (ok) g -= 4.0f * s.k2x * d;
  d = second(part, pos, width, height, x - 1, y, 1, 0, k, &ok);
  if (ok) g += 2.0f * s.k2x * d;
  d = second(part, pos, width, height, x, y + 1, 0, 1, k, &ok);
  if (ok) g += 2.0f * s.k2y * d;
  d = second(part, pos, width, height, x, y, 0, 1, k, &ok);
  if (ok) g -= 4.0f * s.k2y * d;
  d = second(part, pos, width, height, x, y - 1, 0, 1, k, &ok);
  if (ok) g += 2.0f * s.k2y * d;
  // Mixed: the four quads that contain the pixel.
  d = mixed(part, pos, width, height, x, y, k, &ok);
  if (ok) g += 2.0f * s.k2xy * d;
  d = mixed(part, pos, width, height, x - 1, y, k, &ok);
  if (ok) g -= 2.0f * s.k2xy * d;
  d = mixed(part, pos, width, height, x, y - 1, k, &ok);
  if (ok) g -= 2.0f * s.k2xy * d;
  d = mixed(part, pos, width, height, x - 1, y - 1, k, &ok);
  if (ok) g += 2.0f * s.k2xy * d;
  grad[i] = g;
}

// ------------------------------------------------------------------- updates

kernel void uvopt_descend(global const uchar* part, global const float2* grad, int pixels, float rate, float last,
                          global float2* pos) {
  const int i = get_global_id(0);
  if (i >= pixels || part[i] == 0) return;
  const float2 p = pos[i] - rate * grad[i];
  pos[i] = (float2)(fmin(fmax(p.x, 0.0f), last), fmin(fmax(p.y, 0.0f), last));
}

kernel void uvopt_adam(global const uchar* part, global const float2* grad, int pixels, float rate, float beta1,
                       float beta2, float correction1, float correction2, float epsilon, float last,
                       global float2* m, global float2* v, global float2* pos) {
  const int i = get_global_id(0);
  if (i >= pixels || part[i] == 0) return;
  const float2 g = grad[i];
  const float2 mi = beta1 * m[i] + (1.0f - beta1) * g;
  const float2 vi = beta2 * v[i] + (1.0f - beta2) * g * g;
  m[i] = mi;
  v[i] = vi;
  const float2 p = pos[i] - rate * (mi / correction1) / (sqrt(vi / correction2) + epsilon);
  pos[i] = (float2)(fmin(fmax(p.x, 0.0f), last), fmin(fmax(p.y, 0.0f), last));
}

// ------------------------------------------------------------------- the loss

#define LOSS_GROUP 64  // work-group size of uvopt_loss

kernel void uvopt_loss(global const uchar* part, global const float2* pos, global const float4* residual, int width,
                       int height, float cImage, Smoothness s, global float4* partial) {
  local float4 sums[LOSS_GROUP];
  const int i = get_global_id(0), l = get_local_id(0);
  float4 e = (float4)(0.0f);  // (image, first, second, 0), each term counted at one pixel
  if (i < width * height && part[i] != 0) {
    const int k = part[i], x = i % width, y = i / width;
    const float3 r = residual[i].xyz;
    e.x = cImage * dot(r, r);
    const float2 p = pos[i];
    if (same(part, width, height, x + 1, y, k)) {
      const float2 d = P(pos, width, x + 1, y) - p;
      e.y += s.k1x * dot(d, d);
    }
    if (same(part, width, height, x, y + 1, k)) {
      const float2 d = P(pos, width, x, y + 1) - p;
      e.y += s.k1y * dot(d, d);
    }
    bool ok;
    float2 d = second(part, pos, width, height, x, y, 1, 0, k, &ok);
    if (ok) e.z += s.k2x * dot(d, d);
    d = second(part, pos, width, height, x, y, 0, 1, k, &ok);
    if (ok) e.z += s.k2y * dot(d, d);
    d = mixed(part, pos, width, height, x, y, k, &ok);
    if (ok) e.z += s.k2xy * dot(d, d);
  }
  sums[l] = e;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int stride = LOSS_GROUP / 2; stride > 0; stride /= 2) {
    if (l < stride) sums[l] += sums[l + stride];
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (l == 0) partial[get_group_id(0)] = sums[0];
}
