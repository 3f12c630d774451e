// The packed GEMM of the network engine (host/nn/gemm.cpp, which holds the C++ reference):
// C (+)= A B with A (M x depth) packed into row groups and B (depth x N) into column panels,
// so that the inner loop reads both sequentially:
//   Ap[group][k][TILE_ROWS]          rows group*TILE_ROWS ..., zero past M
//   Bp[panel][k][PANEL]              columns panel*PANEL ..., zero past N; PANEL = TILE_VECTORS*VECTOR
// Each work-item computes one TILE_ROWS x PANEL tile in registers: per k, TILE_VECTORS vector
// loads of B, TILE_ROWS scalar broadcasts of A and TILE_ROWS * TILE_VECTORS vector FMAs, with no
// barrier. That is the shape PoCL turns into a register-blocked AVX loop (explicit vectors,
// fully unrolled tile); on a GPU, clBLAST is used instead (host/nn/conv2d.cpp).
//
// A matrix "view" maps (i, j) to the buffer index
//   offset + (i / rowGroup) * rowGroupStride + (i % rowGroup) * row
//          + (j / group) * groupStride + (j % group) * col,
// which covers row-major and transposed matrices and NCHW tensors whose columns (or rows) run
// over the pixels of several images (group = pixels per image, groupStride = values per image).
#include "nn_vector.cl"
#define VIEW(name)                                                                                                     \
  long name##Offset, long name##Row, long name##RowGroup, long name##RowGroupStride, long name##Col, long name##Group, \
      long name##GroupStride
#define VIEW_ARGS(name) \
  name##Offset, name##Row, name##RowGroup, name##RowGroupStride, name##Col, name##Group, name##GroupStride
#define AT(name, i, j)                                                                                 \
  (name##Offset + ((i) / name##RowGroup) * name##RowGroupStride + ((i) % name##RowGroup) * name##Row + \
   ((j) / name##Group) * name##GroupStride + ((j) % name##Group) * name##Col)

// One work-item per (k, group): the TILE_ROWS values of row group `group` at depth k.
kernel void nn_pack_rows(global const float* src, VIEW(src), int rows, int depth, global float* Ap) {
  const int k = get_global_id(0), group = get_global_id(1);
  if (k >= depth) return;
  global float* out = Ap + ((long)group * depth + k) * TILE_ROWS;
  for (int r = 0; r < TILE_ROWS; ++r) {
    const long i = (long)group * TILE_ROWS + r;
    out[r] = i < rows ? src[AT(src, i, (long)k)] : 0.0f;
  }
}

// One work-item per (k, panel): the PANEL values of column panel `panel` at depth k.
kernel void nn_pack_panels(global const float* src, VIEW(src), int cols, int depth, global float* Bp) {
  const int k = get_global_id(0), panel = get_global_id(1);
  if (k >= depth) return;
  global float* out = Bp + ((long)panel * depth + k) * PANEL;
  for (int t = 0; t < PANEL; ++t) {
    const long j = (long)panel * PANEL + t;
    out[t] = j < cols ? src[AT(src, (long)k, j)] : 0.0f;
  }
}

// dst (rows x cols, row-major) = or += the sum of `slices` views src + s * sliceStride, added in
// order: transposes, regroupings, and the slices of nn_gemm_panels_a. One value per work-item.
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

// Stores one vector of the tile (columns j .. j + VECTOR - 1 of row i) into the view C, adding
// bias[i] when `bias` is set and C's old value when `accumulate` is. A vector that stays inside
// one group with unit column stride is one store; one at an edge goes element by element.
inline void storeVector(floatv v, long i, long j, int M, int N, global float* C, VIEW(c), global const float* bias,
                        int hasBias, int accumulate) {
  if (i >= M) return;
  if (hasBias) v += (floatv)(bias[i]);
  if (cCol == 1 && j + VECTOR <= N && j % cGroup + VECTOR <= cGroup) {
    global float* p = C + AT(c, i, j);
    if (accumulate) v += vloadv(0, p);
    vstorev(v, 0, p);
    return;
  }
  float values[VECTOR];
  vstorev(v, 0, values);
  for (int t = 0; t < VECTOR && j + t < N; ++t) {
    global float* p = C + AT(c, i, j + t);
    *p = accumulate ? *p + values[t] : values[t];
  }
}

// The register tile: zeroed, one depth step (TILE_VECTORS vectors of B at `bk`, row r of A as
// the expression A_AT(r)), and stored. Shared by both layouts of A.
#define TILE_ZERO(acc)                                                                                           \
  _Pragma("unroll") for (int r = 0; r < TILE_ROWS; ++r) _Pragma("unroll") for (int c = 0; c < TILE_VECTORS; ++c) \
      acc[r][c] = (floatv)(0.0f)
#define TILE_STEP(acc, bk, A_AT)                                                                      \
  {                                                                                                   \
    floatv bv[TILE_VECTORS];                                                                          \
    _Pragma("unroll") for (int c = 0; c < TILE_VECTORS; ++c) bv[c] = vloadv(0, (bk) + c * VECTOR);    \
    _Pragma("unroll") for (int r = 0; r < TILE_ROWS; ++r) {                                           \
      const floatv av = (floatv)(A_AT(r));                                                            \
      _Pragma("unroll") for (int c = 0; c < TILE_VECTORS; ++c) acc[r][c] = fma(av, bv[c], acc[r][c]); \
    }                                                                                                 \
  }
#define TILE_STORE(acc)                                                                                           \
  _Pragma("unroll") for (int r = 0; r < TILE_ROWS; ++r) _Pragma("unroll") for (int c = 0; c < TILE_VECTORS; ++c)  \
      storeVector(acc[r][c], (long)group* TILE_ROWS + r, (long)panel * PANEL + c * VECTOR, M, N, C, VIEW_ARGS(c), \
                  bias, hasBias, accumulate)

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
  for (int k = 0; k < depth; ++k) TILE_STEP(acc, b + k * PANEL, PACKED_A);
  TILE_STORE(acc);
}

// The same with A (M x depth) in column panels, Ap[k / PANEL][i][k % PANEL]: the layout the
// column kernels write (nn_im2col_panels), so that dW's transpose can take x's columns as they
// are. A row group past M reads row M - 1 instead (its results are not stored). gid2 splits the
// depth into slices of `slice` (a multiple of PANEL), each into its own C at cOffset + gid2 *
// sliceStride, for products too small to keep the cores busy otherwise (nn_copy adds them up).
kernel void nn_gemm_panels_a(int M, int N, int depth, global const float* Ap, global const float* Bp, global float* C,
                             VIEW(c), global const float* bias, int hasBias, int accumulate, int slice,
                             long sliceStride) {
  const int panel = get_global_id(0), group = get_global_id(1);
  if ((long)panel * PANEL >= N || (long)group * TILE_ROWS >= M) return;
  const int begin = get_global_id(2) * slice, end = min(depth, begin + slice);
  cOffset += get_global_id(2) * sliceStride;
  floatv acc[TILE_ROWS][TILE_VECTORS];
  TILE_ZERO(acc);
  const int i0 = group * TILE_ROWS;
  int rowOffset[TILE_ROWS];
  _Pragma("unroll") for (int r = 0; r < TILE_ROWS; ++r) rowOffset[r] = min(i0 + r, M - 1) * PANEL;
  global const float* b = Bp + (long)panel * depth * PANEL;
  for (int k0 = begin; k0 < end; k0 += PANEL) {
    global const float* a = Ap + (long)(k0 / PANEL) * M * PANEL;
    const int run = min(PANEL, end - k0);
#define PANEL_A(r) a[rowOffset[r] + kk]
    for (int kk = 0; kk < run; ++kk) TILE_STEP(acc, b + (k0 + kk) * PANEL, PANEL_A);
  }
  TILE_STORE(acc);
}
