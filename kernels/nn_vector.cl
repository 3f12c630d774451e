// The vector width and register tile the packed GEMM and the column kernels share (included by
// nn_gemm.cl and nn_conv.cl; the host passes the values: gemmBuildOptions in host/nn/gemm.cpp).
#if !defined(TILE_ROWS) || !defined(TILE_VECTORS) || !defined(VECTOR)
#error "build with the host's options: -DTILE_ROWS -DTILE_VECTORS -DVECTOR"
#endif
#define PANEL (TILE_VECTORS * VECTOR)
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define floatv CAT(float, VECTOR)
#define vloadv CAT(vload, VECTOR)
#define vstorev CAT(vstore, VECTOR)
