// Adam with gradient-norm clipping for the network engine (host/nn/adam.cpp, which also holds
// the C++ reference, adamReference). One step, all on the device:
//   nn_sum_squares   per chunk of NORM_CHUNK gradient values, their sum of squares
//   nn_clip_scale    one work-item adds the chunks in order (the same bits every run) and writes
//                    the scale that brings the norm down to the limit (1 when under it or off)
//   nn_adam          the update of one parameter tensor, its gradient times that scale
#ifndef NORM_CHUNK
#error "build nn_adam.cl with the host's options: -DNORM_CHUNK"
#endif

kernel void nn_sum_squares(global const float* g, int n, global float* partial, int offset) {
  const int i = get_global_id(0);
  const int begin = i * NORM_CHUNK, end = min(begin + NORM_CHUNK, n);
  float s = 0.0f;
  for (int k = begin; k < end; ++k) s += g[k] * g[k];
  if (begin < n) partial[offset + i] = s;
}

kernel void nn_clip_scale(global const float* partial, int chunks, float maxNorm, global float* scale) {
  if (get_global_id(0) != 0) return;
  float s = 0.0f;
  for (int k = 0; k < chunks; ++k) s += partial[k];
  const float norm = sqrt(s);
  scale[0] = maxNorm > 0.0f && norm > maxNorm ? maxNorm / norm : 1.0f;
  scale[1] = norm;
}

kernel void nn_adam(global float* w, global const float* g, global float* m, global float* v, global const float* scale,
                    float rate, float beta1, float beta2, float correction1, float correction2, float epsilon, int n) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const float gi = g[i] * scale[0];
  const float mi = beta1 * m[i] + (1.0f - beta1) * gi;
  const float vi = beta2 * v[i] + (1.0f - beta2) * gi * gi;
  m[i] = mi;
  v[i] = vi;
  w[i] -= rate * (mi / correction1) / (sqrt(vi / correction2) + epsilon);
}
