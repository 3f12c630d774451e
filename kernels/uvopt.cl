// UV optimization (paper §4.2; P^o): the objective of host/optimize/objective.hpp, its
// analytic gradient, and the update. Unknowns: each foreground pixel's texel position
// p = (X, Y) inside its part's tile (float2); parts stay fixed. Once a frame, uvopt_terms marks
// the smoothness terms each pixel takes part in. One step:
//   uvopt_bin_count, uvopt_bin_scan, uvopt_bin_scatter
//                    sort the pixels into bins of BIN x BIN texels by the texels of their
//                    bilinear footprint (a counting sort)
//   uvopt_bin_texture   per bin: N(t) = sum w I, D(t) = sum w over the pixels that reach its
//                    texels; T(t) = N / D, stored with D
//   uvopt_bin_adjoint   per bin: the adjoint G(t) = sum w r, stored as G / D and (G / D) . T,
//                    where r = R - I, R(x) = sum_t w T: each pass that needs r rebuilds it from
//                    the texels its footprint reads anyway (no pass of its own, no buffer)
//   uvopt_gradient   dL/dp of the image term: its lookup and texture paths
//   uvopt_smoothness adds dL/dp of the smoothness terms (13-point stencils)
//   uvopt_adam / uvopt_descend   the update, kept inside the tile
//   uvopt_loss       the terms, summed per work-group (host adds the groups in order)
// Reference: host/optimize/objective.cpp. Host side: host/optimize/optimizer.cpp, which defines
// the shared constants, passed as -D build options: BIN (texels per side of a bin), BIN_RUN
// (pixels per work-item of uvopt_bin_count), LOSS_GROUP (work-group size of uvopt_loss).
//
// Why bins: scattering every pixel's four weighted samples with atomics (as the warp's splat
// does) costs a locked instruction per texel and quantity, which bound the step on a CPU. A bin
// instead gathers its pixels and sums in private memory, and is the only writer of its texels.
// The order of the pixels inside a bin varies from run to run, so the sums are kept in 64-bit
// fixed point (2^-31 steps; each sample keeps float precision, the sums are exact), whose
// additions do not depend on the order: a run gives the same bits every time on a device. The bins are laid out
// for CPUs (one work-item a bin, its sums in private memory); on a GPU a work-group a bin with
// the sums in local memory would suit better (not written: no GPU was at hand to measure it).
#include "warp.cl"

#if !defined(BIN) || !defined(BIN_RUN) || !defined(LOSS_GROUP)
#error "build uvopt.cl with the host's options: -DBIN -DBIN_RUN -DLOSS_GROUP (and warp.cl's)"
#endif

#include "uvopt_bins.cl"

inline long8 toFixed8(float8 value) { return convert_long8(value * FIXED_ONE + copysign((float8)(0.5f), value)); }

inline float fromFixed(long q) { return (float)q * (1.0f / FIXED_ONE); }

// The sums of a bin's texels, four quantities each ((B, G, R, weight) or the residual's
// (B, G, R, unused)), over the bin and a border of one texel: every texel of a member's
// footprint falls inside, so the sums need no tests. A sparse bin (below) also counts the
// footprints that touched each texel, to list them: it writes those alone. A full one writes
// all its texels (0 where no footprint reached, which no pixel reads).
#define PADDED (BIN + 2)

typedef struct {
  long sum[4 * PADDED * PADDED];
  int hits[PADDED * PADDED];
} BinSums;

// A bin with fewer members than this clears and lists only its members' footprints (a 256x256
// frame in 200-texel tiles puts a few pixels in most bins); a fuller one clears all its sums
// and scans them.
#define SPARSE_BIN 64

// The order in which a bin visits its members (see sumBin).
#define MEMBER_STRIDE 8

// The padded index of the tile's texel c in the bin.
inline int paddedIndex(const Bin* bin, int2 c) {
  const int2 q = c - bin->origin + (int2)(1);
  return q.y * PADDED + q.x;
}

// The padded index of the top-left texel of the footprint at p, and its fractions.
inline int paddedCorner(const Bin* bin, int tile, float2 p, float2* f) {
  return paddedIndex(bin, footprintAt(p, tile, f));
}

// Adds w * value to the texels of the footprint at padded texel j, fractions f: the footprint's two rows are each two
// neighbouring texels, eight sums side by side, added as one vector.
inline void gatherPixel(int j, float2 f, float4 value, bool sparse, BinSums* s) {
  const float8 top = (float8)((1.0f - f.x) * (1.0f - f.y) * value, f.x * (1.0f - f.y) * value);
  const float8 bottom = (float8)((1.0f - f.x) * f.y * value, f.x * f.y * value);
  vstore8(vload8(0, s->sum + 4 * j) + toFixed8(top), 0, s->sum + 4 * j);
  vstore8(vload8(0, s->sum + 4 * (j + PADDED)) + toFixed8(bottom), 0, s->sum + 4 * (j + PADDED));
  if (!sparse) return;
  vstore2(vload2(0, s->hits + j) + (int2)(1), 0, s->hits + j);
  vstore2(vload2(0, s->hits + j + PADDED) + (int2)(1), 0, s->hits + j + PADDED);
}

inline void clearFootprint(int j, BinSums* s) {
  vstore8((long8)(0), 0, s->sum + 4 * j);
  vstore8((long8)(0), 0, s->sum + 4 * (j + PADDED));
  vstore2((int2)(0), 0, s->hits + j);
  vstore2((int2)(0), 0, s->hits + j + PADDED);
}

// The four texels of the footprint whose top-left texel is t (top-left, right, below, below right).
inline void footprintTexels(global const float4* texture, int t, int texWidth, float4* T) {
  T[0] = texture[t];
  T[1] = texture[t + 1];
  T[2] = texture[t + texWidth];
  T[3] = texture[t + texWidth + 1];
}

// The residual r = R - I: the colour rebuilt from the footprint's texels T (fractions f), minus
// the pixel's own I.
inline float3 residualOf(float2 f, const float4* T, float3 I) {
  return (1.0f - f.x) * (1.0f - f.y) * T[0].xyz + f.x * (1.0f - f.y) * T[1].xyz + (1.0f - f.x) * f.y * T[2].xyz +
         f.x * f.y * T[3].xyz - I;
}

// The residual at a pixel of part k at texel position p.
inline float3 residualAt(float2 p, float3 I, int k, global const float4* texture, constant int* tileOffsets, int tile,
                         int texWidth) {
  float2 f;
  const int2 c = footprintAt(p, tile, &f);
  float4 T[4];
  footprintTexels(texture, tileOffsets[k] + c.y * texWidth + c.x, texWidth, T);
  return residualOf(f, T, I);
}

// The sums over bin b's member pixels (binPixels[first, end)) of w * (value.xyz, 1), value the
// pixel's colour, or its residual where texture is given.
inline void sumBin(const Bin* bin, uint first, uint end, global const int* binPixels, global const float2* pos,
                   global const float4* image, global const float4* texture, constant int* tileOffsets, int tile,
                   int texWidth, BinSums* s) {
  float2 f;
  const bool sparse = end - first < SPARSE_BIN;
  if (sparse) {
    for (uint j = first; j < end; ++j) clearFootprint(paddedCorner(bin, tile, pos[binPixels[j]], &f), s);
  } else {
    for (int j = 0; j < 4 * PADDED * PADDED; ++j) s->sum[j] = 0;
  }
  // Members in strides of MEMBER_STRIDE: the next pixel's footprint is then mostly not the last
  // one's, whose sums were just stored (reading them back waits on the store; measured 23 %
  // faster on the texture pass). The fixed-point sums do not depend on the order.
  for (uint j0 = first; j0 < min(first + MEMBER_STRIDE, end); ++j0)
    for (uint j = j0; j < end; j += MEMBER_STRIDE) {
      const int i = binPixels[j];
      const float2 p = pos[i];
      const int2 c = footprintAt(p, tile, &f);  // once for the residual and the sums
      const float3 I = image[i].xyz;
      float3 v = I;
      if (texture) {
        float4 T[4];
        footprintTexels(texture, tileOffsets[bin->part] + c.y * texWidth + c.x, texWidth, T);
        v = residualOf(f, T, I);
      }
      gatherPixel(paddedIndex(bin, c), f, (float4)(v, 1.0f), sparse, s);
    }
}

inline bool inBin(const Bin* bin, int j) {
  const int x = j % PADDED - 1, y = j / PADDED - 1;
  return x >= 0 && y >= 0 && x < bin->size.x && y < bin->size.y;
}

// The texels the bin writes (padded indices into list): a sparse bin's that some member's
// footprint touched, each once; all of a full bin's. Returns how many.
inline int touchedTexels(const Bin* bin, uint first, uint end, global const int* binPixels, global const float2* pos,
                         int tile, BinSums* s, int* list) {
  int n = 0;
  if (end - first < SPARSE_BIN) {
    for (uint m = first; m < end; ++m) {
      float2 f;
      const int c = paddedCorner(bin, tile, pos[binPixels[m]], &f);
      const int corners[4] = {c, c + 1, c + PADDED, c + PADDED + 1};
      for (int k = 0; k < 4; ++k)
        if (s->hits[corners[k]] != 0 && inBin(bin, corners[k])) {
          list[n++] = corners[k];
          s->hits[corners[k]] = 0;
        }
    }
  } else {
    for (int y = 0; y < bin->size.y; ++y)
      for (int x = 0; x < bin->size.x; ++x) list[n++] = (y + 1) * PADDED + x + 1;
  }
  return n;
}

// Bin b's sums over its members and the texels they touched (list); returns how many, 0 for a
// bin without members (whose texels no pixel reads).
inline int sumTouchedTexels(int b, int binsPerSide, int tile, int texWidth, global const uint* binStart,
                            global const int* binPixels, global const float2* pos, global const float4* image,
                            global const float4* texture, constant int* tileOffsets, Bin* bin, BinSums* s, int* list) {
  if (binStart[b + 1] == binStart[b]) return 0;
  *bin = binAt(b, binsPerSide, tile);
  sumBin(bin, binStart[b], binStart[b + 1], binPixels, pos, image, texture, tileOffsets, tile, texWidth, s);
  return touchedTexels(bin, binStart[b], binStart[b + 1], binPixels, pos, tile, s, list);
}

// Texel j (padded) of the bin in the atlas.
inline int atlasTexel(const Bin* bin, int j, constant int* tileOffsets, int texWidth) {
  return tileOffsets[bin->part] + (bin->origin.y + j / PADDED - 1) * texWidth + bin->origin.x + j % PADDED - 1;
}

// texture[t] = (T.b, T.g, T.r, D) at the texels the bin's pixels cover.
kernel void uvopt_bin_texture(global const float2* pos, global const float4* image, global const uint* binStart,
                              global const int* binPixels, constant int* tileOffsets, int bins, int binsPerSide,
                              int tile, int texWidth, global float4* texture) {
  const int b = get_global_id(0);
  if (b >= bins) return;
  Bin bin;
  BinSums s;
  int list[BIN * BIN];
  const int n =
      sumTouchedTexels(b, binsPerSide, tile, texWidth, binStart, binPixels, pos, image, 0, tileOffsets, &bin, &s, list);
  for (int k = 0; k < n; ++k) {
    const long* sum = s.sum + 4 * list[k];
    const float d = fromFixed(sum[3]);
    texture[atlasTexel(&bin, list[k], tileOffsets, texWidth)] =
        d > 0.0f ? (float4)((float3)(fromFixed(sum[0]), fromFixed(sum[1]), fromFixed(sum[2])) / d, d) : (float4)(0.0f);
  }
}

// dL/dp of the image term at a pixel: fractions f, residual r, colour I, and its footprint's
// texels T and adjoints A (see uvopt_bin_adjoint): the lookup path, then the texture path. Kept
// as its own pass: computing it in uvopt_bin_adjoint for the pixels of one bin measured no
// faster (the arithmetic, not the texel reads, is its cost).
inline float2 imageGradient(float2 f, float3 r, float3 I, const float4* T, const float4* A, float cImage) {
  const float dwdx[4] = {-(1.0f - f.y), 1.0f - f.y, -f.y, f.y};
  const float dwdy[4] = {-(1.0f - f.x), -f.x, 1.0f - f.x, f.x};
  float2 g = (float2)(0.0f);
  for (int n = 0; n < 4; ++n) {
    const float sn = dot(r, T[n].xyz) + dot(A[n].xyz, I) - A[n].w;
    g += (float2)(dwdx[n], dwdy[n]) * sn;
  }
  return 2.0f * cImage * g;
}

// The adjoint of the texture, G(t) = sum_x w r(x), stored for the gradient as
// adjoint[t] = (G / D, (G / D) . T) (0 where D = 0): moving p(x) moves T(t) by dw (I - T) / D,
// which changes the loss by dw (G / D) . (I - T).
kernel void uvopt_bin_adjoint(global const float2* pos, global const float4* image, global const float4* texture,
                              global const uint* binStart, global const int* binPixels, constant int* tileOffsets,
                              int bins, int binsPerSide, int tile, int texWidth, global float4* adjoint) {
  const int b = get_global_id(0);
  if (b >= bins) return;
  Bin bin;
  BinSums s;
  int list[BIN * BIN];
  const int n = sumTouchedTexels(b, binsPerSide, tile, texWidth, binStart, binPixels, pos, image, texture, tileOffsets,
                                 &bin, &s, list);
  for (int k = 0; k < n; ++k) {
    const long* sum = s.sum + 4 * list[k];
    const int t = atlasTexel(&bin, list[k], tileOffsets, texWidth);
    const float4 T = texture[t];
    const float3 h =
        T.w > 0.0f ? (float3)(fromFixed(sum[0]), fromFixed(sum[1]), fromFixed(sum[2])) / T.w : (float3)(0.0f);
    adjoint[t] = (float4)(h, dot(h, T.xyz));
  }
}

// ------------------------------------------------------------------- smoothness stencils

// The smoothness terms' weights, already divided by their pair / triple / quad counts.
typedef struct {
  float k1x, k1y;  // first order, per direction
  float k2x, k2y;  // p_xx, p_yy
  float k2xy;      // p_xy (counted twice)
} Smoothness;

inline bool same(global const uchar* part, int w, int h, int x, int y, int k) {
  return x >= 0 && y >= 0 && x < w && y < h && part[y * w + x] == k;
}

// The smoothness terms a pixel takes part in, one bit each (a pair, triple or quad counts when
// all its pixels are of one part). Parts stay fixed, so this is computed once a frame, and the
// stencils below need no tests of their own: they weight every term by its bit, without branches.
enum {
  PAIR_RIGHT,
  PAIR_LEFT,
  PAIR_DOWN,
  PAIR_UP,  // first order: (x, x + e), (x - e, x)
  XX_RIGHT,
  XX_HERE,
  XX_LEFT,  // p_xx centred at x + 1, x, x - 1
  YY_DOWN,
  YY_HERE,
  YY_UP,  // p_yy centred at y + 1, y, y - 1
  QUAD_HERE,
  QUAD_LEFT,
  QUAD_UP,
  QUAD_UP_LEFT  // p_xy of the quads with top-left x, x - 1, ...
};

kernel void uvopt_terms(global const uchar* part, int width, int height, global ushort* terms) {
  const int i = get_global_id(0);
  const int k = i < width * height ? part[i] : 0, x = i % width, y = i / width;
#define S(dx, dy) same(part, width, height, x + (dx), y + (dy), k)
  uint m = 0;
  if (k != 0) {
    m |= S(1, 0) << PAIR_RIGHT | S(-1, 0) << PAIR_LEFT | S(0, 1) << PAIR_DOWN | S(0, -1) << PAIR_UP;
    m |= (S(1, 0) && S(2, 0)) << XX_RIGHT | (S(-1, 0) && S(1, 0)) << XX_HERE | (S(-2, 0) && S(-1, 0)) << XX_LEFT;
    m |= (S(0, 1) && S(0, 2)) << YY_DOWN | (S(0, -1) && S(0, 1)) << YY_HERE | (S(0, -2) && S(0, -1)) << YY_UP;
    m |= (S(1, 0) && S(0, 1) && S(1, 1)) << QUAD_HERE | (S(-1, 0) && S(-1, 1) && S(0, 1)) << QUAD_LEFT;
    m |= (S(0, -1) && S(1, -1) && S(1, 0)) << QUAD_UP | (S(-1, -1) && S(0, -1) && S(-1, 0)) << QUAD_UP_LEFT;
  }
#undef S
  terms[i] = (ushort)m;
}

// The image term's gradient (0 at background pixels and past the frame's end, where the
// smoothness pass adds its part).
kernel void uvopt_gradient(global const uchar* part, global const float2* pos, global const float4* image,
                           global const float4* texture, global const float4* adjoint, constant int* tileOffsets,
                           int pixels, int tile, int texWidth, float cImage, global float2* grad) {
  const int i = get_global_id(0);
  const int k = i < pixels ? part[i] : 0;
  if (k == 0 || cImage == 0.0f) {
    grad[i] = (float2)(0.0f);
    return;
  }
  float2 f;
  const int2 c = footprintAt(pos[i], tile, &f);
  const int t = tileOffsets[k] + c.y * texWidth + c.x;
  float4 T[4], A[4];
  footprintTexels(texture, t, texWidth, T);
  footprintTexels(adjoint, t, texWidth, A);
  const float3 I = image[i].xyz;
  grad[i] = imageGradient(f, residualOf(f, T, I), I, T, A, cImage);
}

// The smoothness terms read positions up to two pixels away. `padded` holds the frame's
// positions with a margin of `margin` (>= two rows and two pixels) before and after, so that
// those reads need no bounds tests: a term reaching past the frame (or wrapping round a row)
// has its bit off. The two passes below are written with scalars and without branches, which
// lets PoCL run a work-group's items as SIMD lanes (it does not vectorise float2 code); the
// frame's buffers are padded to whole work-groups.
typedef struct {
  float c, l1, l2, r1, r2, u1, u2, d1, d2, ul, ur, dl, dr;
} Neighbourhood;

// One coordinate (0: X, 1: Y) of the positions around pixel i.
__attribute__((always_inline)) inline Neighbourhood neighbourhood(global const float* padded, int margin, int width,
                                                                  int i, int coordinate) {
  global const float* p = padded + 2 * (margin + i) + coordinate;
  const int row = 2 * width;
  Neighbourhood n;
  n.c = p[0];
  n.l1 = p[-2];
  n.l2 = p[-4];
  n.r1 = p[2];
  n.r2 = p[4];
  n.u1 = p[-row];
  n.u2 = p[-2 * row];
  n.d1 = p[row];
  n.d2 = p[2 * row];
  n.ul = p[-row - 2];
  n.ur = p[-row + 2];
  n.dl = p[row - 2];
  n.dr = p[row + 2];
  return n;
}

inline float on(uint terms, int bit) { return (float)((terms >> bit) & 1u); }

// dL/dp of the smoothness terms along one coordinate.
__attribute__((always_inline)) inline float smoothnessGradient(uint m, Smoothness s, Neighbourhood n) {
  float g = 0.0f;
  // First order: pairs (x - e, x) and (x, x + e).
  g -= 2.0f * s.k1x * on(m, PAIR_RIGHT) * (n.r1 - n.c);
  g += 2.0f * s.k1x * on(m, PAIR_LEFT) * (n.c - n.l1);
  g -= 2.0f * s.k1y * on(m, PAIR_DOWN) * (n.d1 - n.c);
  g += 2.0f * s.k1y * on(m, PAIR_UP) * (n.c - n.u1);
  // Second order along x and y: the triples centred at x - e, x, x + e.
  g += 2.0f * s.k2x * on(m, XX_RIGHT) * (n.c - 2.0f * n.r1 + n.r2);
  g -= 4.0f * s.k2x * on(m, XX_HERE) * (n.l1 - 2.0f * n.c + n.r1);
  g += 2.0f * s.k2x * on(m, XX_LEFT) * (n.l2 - 2.0f * n.l1 + n.c);
  g += 2.0f * s.k2y * on(m, YY_DOWN) * (n.c - 2.0f * n.d1 + n.d2);
  g -= 4.0f * s.k2y * on(m, YY_HERE) * (n.u1 - 2.0f * n.c + n.d1);
  g += 2.0f * s.k2y * on(m, YY_UP) * (n.u2 - 2.0f * n.u1 + n.c);
  // Mixed: the four quads that contain the pixel.
  g += 2.0f * s.k2xy * on(m, QUAD_HERE) * (n.dr - n.r1 - n.d1 + n.c);
  g -= 2.0f * s.k2xy * on(m, QUAD_LEFT) * (n.d1 - n.c - n.dl + n.l1);
  g -= 2.0f * s.k2xy * on(m, QUAD_UP) * (n.r1 - n.ur - n.c + n.u1);
  g += 2.0f * s.k2xy * on(m, QUAD_UP_LEFT) * (n.c - n.u1 - n.l1 + n.ul);
  return g;
}

kernel void uvopt_smoothness(global const ushort* terms, global const float* padded, int margin, int width,
                             Smoothness s, global float* grad) {
  const int i = get_global_id(0);
  const uint m = terms[i];
  grad[2 * i] += smoothnessGradient(m, s, neighbourhood(padded, margin, width, i, 0));
  grad[2 * i + 1] += smoothnessGradient(m, s, neighbourhood(padded, margin, width, i, 1));
}

// The smoothness terms counted at pixel i (the pair, triples and quad that start there) along one
// coordinate: (first order, second order).
__attribute__((always_inline)) inline float2 smoothnessTerms(uint m, Smoothness s, Neighbourhood n) {
  const float dx = n.r1 - n.c, dy = n.d1 - n.c;
  const float xx = n.l1 - 2.0f * n.c + n.r1, yy = n.u1 - 2.0f * n.c + n.d1, xy = n.dr - n.r1 - n.d1 + n.c;
  return (float2)(s.k1x * on(m, PAIR_RIGHT) * dx * dx + s.k1y * on(m, PAIR_DOWN) * dy * dy,
                  s.k2x * on(m, XX_HERE) * xx * xx + s.k2y * on(m, YY_HERE) * yy * yy +
                      s.k2xy * on(m, QUAD_HERE) * xy * xy);
}

// ------------------------------------------------------------------- updates

// One work-item per coordinate (X and Y of pixel j / 2), scalar and branch-free (SIMD lanes on
// PoCL); background pixels keep their positions (and their m, v stay 0).
kernel void uvopt_descend(global const uchar* part, global const float* grad, float rate, float last,
                          global float* pos) {
  const int j = get_global_id(0);
  const float p = fmin(fmax(pos[j] - rate * grad[j], 0.0f), last);
  pos[j] = part[j / 2] != 0 ? p : pos[j];
}

kernel void uvopt_adam(global const uchar* part, global const float* grad, float rate, float beta1, float beta2,
                       float correction1, float correction2, float epsilon, float last, global float* m,
                       global float* v, global float* pos) {
  const int j = get_global_id(0);
  const bool fg = part[j / 2] != 0;
  const float g = fg ? grad[j] : 0.0f;
  const float mj = beta1 * m[j] + (1.0f - beta1) * g;
  const float vj = beta2 * v[j] + (1.0f - beta2) * g * g;
  m[j] = mj;
  v[j] = vj;
  const float p = fmin(fmax(pos[j] - rate * (mj / correction1) / (sqrt(vj / correction2) + epsilon), 0.0f), last);
  pos[j] = fg ? p : pos[j];
}

// ------------------------------------------------------------------- the loss

kernel void uvopt_loss(global const uchar* part, global const ushort* terms, global const float* padded, int margin,
                       global const float2* pos, global const float4* image, global const float4* texture,
                       constant int* tileOffsets, int pixels, int width, int tile, int texWidth, float cImage,
                       Smoothness s, global float4* partial) {
  local float4 sums[LOSS_GROUP];
  const int i = get_global_id(0), l = get_local_id(0);
  float4 e = (float4)(0.0f);  // (image, first, second, 0), each term counted at one pixel
  if (i < pixels && part[i] != 0) {
    const float3 r = residualAt(pos[i], image[i].xyz, part[i], texture, tileOffsets, tile, texWidth);
    e.x = cImage * dot(r, r);
    const uint m = terms[i];
    e.yz = smoothnessTerms(m, s, neighbourhood(padded, margin, width, i, 0)) +
           smoothnessTerms(m, s, neighbourhood(padded, margin, width, i, 1));
  }
  sums[l] = e;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int stride = LOSS_GROUP / 2; stride > 0; stride /= 2) {
    if (l < stride) sums[l] += sums[l + stride];
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (l == 0) partial[get_group_id(0)] = sums[0];
}
