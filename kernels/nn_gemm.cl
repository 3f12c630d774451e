// The packed GEMM of the network engine (host/nn/gemm.cpp, which holds the C++ reference):
// C (+)= A B with A (M x depth) packed into row groups and B (depth x N) into column panels,
// so that the inner loop reads both sequentially:
//   Ap[group][k][TILE_ROWS]          rows group*TILE_ROWS ..., zero past M
//   Bp[panel][k][PANEL]              columns panel*PANEL ..., zero past N; PANEL = TILE_VECTORS*VECTOR
// Each work-item computes one TILE_ROWS x PANEL tile in registers: per k, TILE_VECTORS vector
// loads of B, TILE_ROWS scalar broadcasts of A and TILE_ROWS * TILE_VECTORS vector FMAs, with no
// barrier. That is the shape PoCL turns into a register-blocked AVX loop (explicit vectors,
// fully unrolled tile); on a GPU, clBLAST is used instead (host/nn/conv2d.cpp).
// Matrices are "views" (nn_tile.cl).
#include "nn_tile.cl"
// A run of a view's indices along one dimension, stepped without dividing (a 64-bit division
// per value made the packing kernels 10x slower on PoCL): `at` is the index's share of the
// buffer offset, from position `i` on, for that dimension's stride, group and group stride.
typedef struct {
  long at, inGroup;
  long stride, group, groupStride;
} ViewRun;
inline ViewRun viewRun(long i, long stride, long group, long groupStride) {
  const long inGroup = i % group;
  return (ViewRun){(i / group) * groupStride + inGroup * stride, inGroup, stride, group, groupStride};
}
inline void nextInRun(ViewRun* r) {
  r->at += r->stride;
  if (++r->inGroup < r->group) return;
  r->inGroup = 0;
  r->at += r->groupStride - r->group * r->stride;
}

// One work-item per (k, group): the TILE_ROWS values of row group `group` at depth k.
kernel void nn_pack_rows(global const float* src, VIEW(src), int rows, int depth, global float* Ap) {
  const int k = get_global_id(0), group = get_global_id(1);
  if (k >= depth) return;
  global float* out = Ap + ((long)group * depth + k) * TILE_ROWS;
  const long column = srcOffset + (k / srcGroup) * srcGroupStride + (k % srcGroup) * srcCol;
  ViewRun i = viewRun((long)group * TILE_ROWS, srcRow, srcRowGroup, srcRowGroupStride);
  for (int r = 0; r < TILE_ROWS; ++r, nextInRun(&i)) out[r] = group * TILE_ROWS + r < rows ? src[column + i.at] : 0.0f;
}

// One work-item per (k, panel): the PANEL values of column panel `panel` at depth k.
kernel void nn_pack_panels(global const float* src, VIEW(src), int cols, int depth, global float* Bp) {
  const int k = get_global_id(0), panel = get_global_id(1);
  if (k >= depth) return;
  global float* out = Bp + ((long)panel * depth + k) * PANEL;
  const long row = srcOffset + (k / srcRowGroup) * srcRowGroupStride + (k % srcRowGroup) * srcRow;
  ViewRun j = viewRun((long)panel * PANEL, srcCol, srcGroup, srcGroupStride);
  for (int t = 0; t < PANEL; ++t, nextInRun(&j)) out[t] = panel * PANEL + t < cols ? src[row + j.at] : 0.0f;
}

// dst (rows x cols, row-major) = or += the sum of `slices` views src + s * sliceStride, added in
// order: transposes, regroupings, and the depth slices of dW's product (nn_conv.cl). One value per work-item.
kernel void nn_copy(global const float* src, VIEW(src), int slices, long sliceStride, int rows, int cols,
                    int accumulate, global float* dst) {
  const int j = get_global_id(0), i = get_global_id(1);
  if (j >= cols || i >= rows) return;
  const long at = AT(src, (long)i, (long)j);
  float v = src[at];
  for (int s = 1; s < slices; ++s) v += src[at + s * sliceStride];
  global float* out = dst + (long)i * cols + j;
  *out = accumulate ? *out + v : v;
}

// gid0 = column panel, gid1 = row group (a work-group is several row groups of one panel, so
// the panel stays in cache while they run one after another).
kernel void nn_gemm_packed(int M, int N, int depth, global const float* Ap, global const float* Bp, global float* C,
                           VIEW(c), global const float* bias, int hasBias, int accumulate) {
  const int panel = get_global_id(0), group = get_global_id(1);
  if ((long)panel * PANEL >= N || (long)group * TILE_ROWS >= M) return;
  floatv acc[TILE_ROWS][TILE_VECTORS];
  TILE_ZERO(acc);
  global const float* a = Ap + (long)group * depth * TILE_ROWS;
  global const float* b = Bp + (long)panel * depth * PANEL;
#define PACKED_A(r) a[k * TILE_ROWS + (r)]
#define PACKED_B(c) vloadv(0, b + k * PANEL + (c)*VECTOR)
  for (int k = 0; k < depth; ++k) TILE_STEP(acc, PACKED_B, PACKED_A);
  TILE_STORE(acc);
}
