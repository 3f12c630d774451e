// What a device does at most, for `tuv bench` (host/bench/limits.cpp): streaming copy and triad
// written the way PoCL vectorises them (one scalar per work-item: the compiler turns the loop
// over a work-group's items into SIMD; float4 work-items vectorise worse there), and
// independent FMA chains with no memory traffic, FMA_CHAINS of them a work-item, each
// FMA_WIDTH lanes wide (1: scalar work-items, for PoCL to vectorise across; 16: explicit).
#if !defined(FMA_CHAINS) || !defined(FMA_WIDTH)
#error "FMA_CHAINS and FMA_WIDTH must be defined (host/bench/limits.cpp)"
#endif

kernel void limits_copy(global float* restrict a, const global float* restrict b) {
  const size_t i = get_global_id(0);
  a[i] = b[i];
}

kernel void limits_triad(global float* restrict a, const global float* restrict b, const global float* restrict c,
                         float s) {
  const size_t i = get_global_id(0);
  a[i] = fma(s, c[i], b[i]);
}

#if FMA_WIDTH == 1
typedef float lanes;
#define SUM(v) (v)
#elif FMA_WIDTH == 16
typedef float16 lanes;
#define SUM(v) ((v).s0 + (v).s5 + (v).sa + (v).sf)
#else
#error "FMA_WIDTH is 1 or 16"
#endif

// FMA_CHAINS chains of `iterations` dependent FMAs each; the sum keeps every chain alive.
kernel void limits_fma(global float* out, int iterations) {
  lanes x[FMA_CHAINS];
  for (int k = 0; k < FMA_CHAINS; ++k) x[k] = (lanes)((float)get_global_id(0) * 1e-7f + (float)k);
  const lanes m = (lanes)(0.9999f), c = (lanes)(1e-4f);
  for (int i = 0; i < iterations; ++i) {
#pragma unroll
    for (int k = 0; k < FMA_CHAINS; ++k) x[k] = fma(x[k], m, c);
  }
  float s = 0.0f;
  for (int k = 0; k < FMA_CHAINS; ++k) s += SUM(x[k]);
  out[get_global_id(0)] = s;
}
