// Conv2d's own kernels around the packed GEMM (host/nn/conv2d.cpp; the GEMM is nn_gemm.cl, built
// with the same -D options). A convolution of x (N x C x H x W) with a kernel of K x K, stride S
// and zero padding P is the product of the weights (Co x C K K) with the "columns" of x: row
// r = (c, ky, kx), column j = a pixel (oy, ox) of output image n, value x[n, c, oy S + ky - P,
// ox S + kx - P] (0 outside). The columns are never stored whole: they are written straight into
// the GEMM's packed panels, for the images of one chunk (`first` on).
//   nn_conv_implicit     the convolution at stride 1 with output rows of whole vectors, its
//                        GEMM reading x itself (no columns): the forward, and dx as the
//                        convolution of dy with the flipped kernel
//   nn_pad               a chunk of images with their zero border, so that the column kernels
//                        need no bounds checks and read whole vectors (stride 1)
//   nn_im2col_panels     columns as B (rows r, columns j) for the other convolutions
//   nn_conv_weight_gradient  dW's transpose, its GEMM reading x itself
//   nn_col2im            dx from dcol (C K K x pixels), each dx value a gather: no write races
//   nn_bias_partial, nn_bias_gradient  db[o] = sum over images and pixels of dy[n, o]
//   nn_add_bias          y[n, o, p] += b[o] (for the clBLAST path)
#include "nn_tile.cl"

// The geometry every kernel takes, in this order.
#define GEOMETRY int C, int H, int W, int K, int S, int P, int OH, int OW

// Speed on PoCL: integer division is slow there, and the column kernels once spent most of their
// time on it (3x the GEMM's time, at 7 divisions per value), so each work-item splits its first
// row and column once and steps the indices from there.

// A column row r as (channel, kernel row, kernel column).
typedef struct {
  int c, ky, kx;
} Tap;
inline Tap tapOf(int r, int K) { return (Tap){r / (K * K), r / K % K, r % K}; }
// A column j as (image, output row, output column).
typedef struct {
  int n, oy, ox;
} Pixel;
inline Pixel pixelOf(int first, int j, int OH, int OW) {
  const int plane = OH * OW, p = j % plane;
  return (Pixel){first + j / plane, p / OW, p % OW};
}
inline void nextPixel(Pixel* q, int OH, int OW) {
  if (++q->ox < OW) return;
  q->ox = 0;
  if (++q->oy < OH) return;
  q->oy = 0;
  ++q->n;
}

inline float columnValue(global const float* x, Tap t, Pixel q, GEOMETRY) {
  const int iy = q.oy * S + t.ky - P, ix = q.ox * S + t.kx - P;
  if (iy < 0 || iy >= H || ix < 0 || ix >= W) return 0.0f;
  return x[((long)q.n * C + t.c) * H * W + (long)iy * W + ix];
}

// Bp[panel][r][PANEL] for rows r < C K K and columns j < cols (zero past cols).
kernel void nn_im2col_panels(global const float* x, int first, int cols, GEOMETRY, global float* Bp) {
  const int r = get_global_id(0), panel = get_global_id(1);
  const int rows = C * K * K;
  if (r >= rows) return;
  global float* out = Bp + ((long)panel * rows + r) * PANEL;
  const Tap t = tapOf(r, K);
  const int j0 = panel * PANEL;
  Pixel q = pixelOf(first, j0, OH, OW);
  for (int i = 0; i < PANEL;) {
    if (P == 0 && S == 1 && i + VECTOR <= PANEL && j0 + i + VECTOR <= cols && q.ox + VECTOR <= OW) {
      // A padded input at stride 1: VECTOR pixels of one output row read one run of x.
      const long at = (((long)q.n * C + t.c) * H + q.oy + t.ky) * W + q.ox + t.kx;
      vstorev(vloadv(0, x + at), 0, out + i);
      i += VECTOR;
      q.ox += VECTOR - 1;
    } else {
      out[i] = j0 + i < cols ? columnValue(x, t, q, C, H, W, K, S, P, OH, OW) : 0.0f;
      ++i;
    }
    nextPixel(&q, OH, OW);
  }
}

// out = W' x at stride 1 as an implicit GEMM, no columns: each vector of the tile's B is VECTOR
// pixels of one output row (OW a multiple of VECTOR), which are one run of an input row, read
// straight from x (padded: no bounds). Ap holds the weights packed in row groups, depth
// channels x K x K in (c, ky, kx) order. gid0 = panel of output pixels, gid1 = row group.
kernel void nn_conv_implicit(int M, int N, global const float* Ap, global const float* x, int first, int channels,
                             int H, int W, int K, int OH, int OW, global float* C, VIEW(c), global const float* bias,
                             int hasBias, int accumulate) {
  const int panel = get_global_id(0), group = get_global_id(1);
  if ((long)panel * PANEL >= N || (long)group * TILE_ROWS >= M) return;
  long pixel[TILE_VECTORS];  // where each vector's first pixel reads x at tap (0, 0, 0)
  _Pragma("unroll") for (int v = 0; v < TILE_VECTORS; ++v) {
    const int j = panel * PANEL + v * VECTOR;
    const Pixel q = pixelOf(first, min(j, N - 1), OH, OW);
    pixel[v] = j < N ? ((long)q.n * channels * H + q.oy) * W + q.ox : 0;  // past N: any valid address
  }
  floatv acc[TILE_ROWS][TILE_VECTORS];
  TILE_ZERO(acc);
  global const float* a = Ap + (long)group * channels * K * K * TILE_ROWS;
  int k = 0;
  for (int ch = 0; ch < channels; ++ch)
    for (int ky = 0; ky < K; ++ky) {
      global const float* row = x + ((long)ch * H + ky) * W;
      for (int kx = 0; kx < K; ++kx, ++k) {
#define IMPLICIT_A(r) a[k * TILE_ROWS + (r)]
#define IMPLICIT_B(c) vloadv(0, row + kx + pixel[c])
        TILE_STEP(acc, IMPLICIT_B, IMPLICIT_A);
      }
    }
  TILE_STORE(acc);
}

// dW's transpose (taps x output channels) = columns(x) dy^T as an implicit GEMM: the tile's A
// (rows = taps (c, ky, kx), depth = output pixels) read from the padded input itself, B = dy's
// transposed panels (nn_pack_panels). Any stride. gid0 = panel of output channels, gid1 = row
// group of taps, gid2 = slice of the pixels (`slice` each, into C at cOffset + gid2 *
// sliceStride, added up by nn_copy).
kernel void nn_conv_weight_gradient(int M, int N, int depth, global const float* Bp, global const float* x, int first,
                                    int channels, int H, int W, int K, int S, int OH, int OW, global float* C, VIEW(c),
                                    global const float* bias, int hasBias, int accumulate, int slice,
                                    long sliceStride) {
  const int panel = get_global_id(0), group = get_global_id(1);
  if ((long)panel * PANEL >= N || (long)group * TILE_ROWS >= M) return;
  const int begin = get_global_id(2) * slice, end = min(depth, begin + slice);
  cOffset += get_global_id(2) * sliceStride;
  long tap[TILE_ROWS];  // where each row's tap reads x, from its pixel's corner
  _Pragma("unroll") for (int r = 0; r < TILE_ROWS; ++r) {
    const Tap t = tapOf(min(group * TILE_ROWS + r, M - 1), K);
    tap[r] = ((long)t.c * H + t.ky) * W + t.kx;
  }
  floatv acc[TILE_ROWS][TILE_VECTORS];
  TILE_ZERO(acc);
  global const float* b = Bp + (long)panel * depth * PANEL;
  Pixel q = pixelOf(first, begin, OH, OW);
  for (int j = begin; j < end;) {
    // A run of pixels along one output row: x steps by S.
    const int run = min(OW - q.ox, end - j);
    global const float* corner = x + ((long)q.n * channels * H + q.oy * S) * W + q.ox * S;
    global const float* bk = b + (long)j * PANEL;
    for (int t = 0; t < run; ++t) {
#define DW_A(r) corner[tap[r] + t * S]
#define DW_B(c) vloadv(0, bk + t * PANEL + (c)*VECTOR)
      TILE_STEP(acc, DW_B, DW_A);
    }
    j += run;
    q.ox += run - 1;
    nextPixel(&q, OH, OW);
  }
  TILE_STORE(acc);
}

// xp[m, c] = x[first + m, c] with P zeros around it; one work-item per row of xp (rows of them),
// so that the division stays out of the per-value loop.
kernel void nn_pad(global const float* x, int first, int rows, int C, int H, int W, int P, global float* xp) {
  const int row = get_global_id(0);
  if (row >= rows) return;
  const int PW = W + 2 * P, PH = H + 2 * P;
  const int iy = row % PH - P, plane = row / PH;
  global float* out = xp + (long)row * PW;
  if (iy < 0 || iy >= H) {
    for (int i = 0; i < PW; ++i) out[i] = 0.0f;
    return;
  }
  global const float* in = x + ((long)first * C + plane) * H * W + (long)iy * W;
  for (int i = 0; i < P; ++i) out[i] = out[PW - 1 - i] = 0.0f;
  for (int i = 0; i < W; ++i) out[P + i] = in[i];
}

// dx[first + m, c, iy, ix] = sum over the (ky, kx) whose output pixel lands on a stride step.
// dcol is C K K x cols, row-major; one work-item per dx value of the chunk (count values).
kernel void nn_col2im(global const float* dcol, int first, int cols, int count, GEOMETRY, global float* dx) {
  const int i = get_global_id(0);
  if (i >= count) return;
  const int ix = i % W, iy = i / W % H, c = i / (W * H) % C, m = i / (W * H * C);
  float s = 0.0f;
  for (int ky = 0; ky < K; ++ky) {
    const int ty = iy + P - ky;
    if (ty < 0 || (S > 1 && ty % S != 0) || ty / S >= OH) continue;
    for (int kx = 0; kx < K; ++kx) {
      const int tx = ix + P - kx;
      if (tx < 0 || (S > 1 && tx % S != 0) || tx / S >= OW) continue;
      const int r = (c * K + ky) * K + kx, j = (m * OH + ty / S) * OW + tx / S;
      s += dcol[(long)r * cols + j];
    }
  }
  dx[(long)first * C * H * W + i] = s;
}

// db in two steps, each in a fixed order (the same bits every run): one work-item per (image,
// output channel) sums its pixels, then one per output channel sums the images.
kernel void nn_bias_partial(global const float* dy, int images, int channels, int plane, global float* partial) {
  const int i = get_global_id(0);
  if (i >= images * channels) return;
  global const float* row = dy + (long)i * plane;
  float s = 0.0f;
  for (int p = 0; p < plane; ++p) s += row[p];
  partial[i] = s;
}

kernel void nn_bias_gradient(global const float* partial, int images, int channels, int accumulate, global float* db) {
  const int o = get_global_id(0);
  if (o >= channels) return;
  float s = 0.0f;
  for (int n = 0; n < images; ++n) s += partial[n * channels + o];
  db[o] = accumulate ? db[o] + s : s;
}

kernel void nn_add_bias(global float* y, global const float* b, int channels, int plane, int count) {
  const int i = get_global_id(0);
  if (i < count) y[i] += b[i / plane % channels];
}
