// What the packed GEMM and the convolution kernels share (included by nn_gemm.cl and
// nn_conv.cl): the vector width and register tile (the host passes the values:
// gemmBuildOptions in host/nn/gemm.cpp), matrix views, and the tile's zero / step / store.
#if !defined(TILE_ROWS) || !defined(TILE_VECTORS) || !defined(VECTOR)
#error "build with the host's options: -DTILE_ROWS -DTILE_VECTORS -DVECTOR"
#endif
#define PANEL (TILE_VECTORS * VECTOR)
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define floatv CAT(float, VECTOR)
#define vloadv CAT(vload, VECTOR)
#define vstorev CAT(vstore, VECTOR)

// A matrix "view" maps (i, j) to the buffer index
//   offset + (i / rowGroup) * rowGroupStride + (i % rowGroup) * row
//          + (j / group) * groupStride + (j % group) * col,
// which covers row-major and transposed matrices and NCHW tensors whose columns (or rows) run
// over the pixels of several images (group = pixels per image, groupStride = values per image).
#define VIEW(name)                                                                                                     \
  long name##Offset, long name##Row, long name##RowGroup, long name##RowGroupStride, long name##Col, long name##Group, \
      long name##GroupStride
#define VIEW_ARGS(name) \
  name##Offset, name##Row, name##RowGroup, name##RowGroupStride, name##Col, name##Group, name##GroupStride
#define AT(name, i, j)                                                                                 \
  (name##Offset + ((i) / name##RowGroup) * name##RowGroupStride + ((i) % name##RowGroup) * name##Row + \
   ((j) / name##Group) * name##GroupStride + ((j) % name##Group) * name##Col)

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

// The register tile: zeroed, one depth step (vector c of B as the expression B_AT(c), row r of
// A as A_AT(r)), and stored. Shared by every layout of A and B.
#define TILE_ZERO(acc)                                                                                           \
  _Pragma("unroll") for (int r = 0; r < TILE_ROWS; ++r) _Pragma("unroll") for (int c = 0; c < TILE_VECTORS; ++c) \
      acc[r][c] = (floatv)(0.0f)
#define TILE_STEP(acc, B_AT, A_AT)                                                                    \
  {                                                                                                   \
    floatv bv[TILE_VECTORS];                                                                          \
    _Pragma("unroll") for (int c = 0; c < TILE_VECTORS; ++c) bv[c] = B_AT(c);                         \
    _Pragma("unroll") for (int r = 0; r < TILE_ROWS; ++r) {                                           \
      const floatv av = (floatv)(A_AT(r));                                                            \
      _Pragma("unroll") for (int c = 0; c < TILE_VECTORS; ++c) acc[r][c] = fma(av, bv[c], acc[r][c]); \
    }                                                                                                 \
  }
#define TILE_STORE(acc)                                                                                           \
  _Pragma("unroll") for (int r = 0; r < TILE_ROWS; ++r) _Pragma("unroll") for (int c = 0; c < TILE_VECTORS; ++c)  \
      storeVector(acc[r][c], (long)group* TILE_ROWS + r, (long)panel * PANEL + c * VECTOR, M, N, C, VIEW_ARGS(c), \
                  bias, hasBias, accumulate)
