// What a device does at most, for `tuv bench` (host/bench/limits.cpp): streaming copy and triad
// written the way PoCL vectorises them (one scalar per work-item: the compiler turns the loop
// over a work-group's items into SIMD; float4 work-items vectorise worse there), and
// independent FMA chains with no memory traffic, FMA_CHAINS of them a work-item, each
// FMA_WIDTH lanes wide (1: scalar work-items, for PoCL to vectorise across; 16: explicit).
#if !defined(FMA_CHAINS) || !defined(FMA_WIDTH) || FMA_CHAINS > 16
#error "FMA_CHAINS (1..16) and FMA_WIDTH must be defined (host/bench/limits.cpp)"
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

// FMA_CHAINS chains of `iterations` dependent FMAs each; the sum keeps every chain alive. The
// chains are named variables, not an array: PoCL kept an array of them in memory (the float16
// probe read half of what the GEMM reaches, the scalar one an unvectorised rate).
#define CHAINS(OP) OP(0) OP(1) OP(2) OP(3) OP(4) OP(5) OP(6) OP(7) OP(8) OP(9) OP(10) OP(11) OP(12) OP(13) OP(14) OP(15)
#define START(k) lanes x##k = (lanes)(seed + (float)k);
#define STEP(k) \
  if (k < FMA_CHAINS) x##k = fma(x##k, m, c);
#define ADD(k) \
  if (k < FMA_CHAINS) s += SUM(x##k);
kernel void limits_fma(global float* out, int iterations) {
  const float seed = (float)get_global_id(0) * 1e-7f;
  CHAINS(START)
  const lanes m = (lanes)(0.9999f), c = (lanes)(1e-4f);
  for (int i = 0; i < iterations; ++i) {
    CHAINS(STEP)
  }
  float s = 0.0f;
  CHAINS(ADD)
  out[get_global_id(0)] = s;
}
