// Element-wise arithmetic of the network engine (host/nn/elementwise.cpp, which holds the C++
// reference). One work-item per value; an output may be one of the inputs (each work-item reads
// its value before writing it).

kernel void nn_add(global const float* a, global const float* b, int n, global float* y) {
  const int i = get_global_id(0);
  if (i < n) y[i] = a[i] + b[i];
}

kernel void nn_multiply(global const float* a, global const float* b, int n, global float* y) {
  const int i = get_global_id(0);
  if (i < n) y[i] = a[i] * b[i];
}

kernel void nn_accumulate(global float* dst, global const float* src, float factor, int n) {
  const int i = get_global_id(0);
  if (i < n) dst[i] += factor * src[i];
}

kernel void nn_scale(global const float* x, float factor, int n, global float* y) {
  const int i = get_global_id(0);
  if (i < n) y[i] = factor * x[i];
}

// x[i] = 0 where |x[i]| < threshold (phase 3's gradients of the image terms, as the official
// tf.where(tf.less(tf.abs(g), 1e2), 0, g)).
kernel void nn_zero_below(global float* x, float threshold, int n) {
  const int i = get_global_id(0);
  if (i < n && fabs(x[i]) < threshold) x[i] = 0.0f;
}
