// Fully connected layer of the network engine (host/nn/dense.cpp, which holds the C++ reference):
// x read as N x F x P, weight O x F, y N x O x P. Sizes are small (the discriminator's head), so
// each value is one work-item's loop over the summed index, in a fixed order.

kernel void nn_dense_forward(global const float* x, global const float* weight, global const float* bias, int n,
                             int features, int outputs, int positions, global float* y) {
  const int i = get_global_id(0);
  if (i >= n * outputs * positions) return;
  const int p = i % positions, o = i / positions % outputs, b = i / positions / outputs;
  global const float* xb = x + b * features * positions + p;
  global const float* wo = weight + o * features;
  float s = 0.0f;
  for (int f = 0; f < features; ++f) s += wo[f] * xb[f * positions];
  y[i] = s + bias[o];
}

kernel void nn_dense_input_grad(global const float* dy, global const float* weight, int n, int features, int outputs,
                                int positions, global float* dx) {
  const int i = get_global_id(0);
  if (i >= n * features * positions) return;
  const int p = i % positions, f = i / positions % features, b = i / positions / features;
  global const float* dyb = dy + b * outputs * positions + p;
  float s = 0.0f;
  for (int o = 0; o < outputs; ++o) s += weight[o * features + f] * dyb[o * positions];
  dx[i] = s;
}

kernel void nn_dense_weight_grad(global const float* x, global const float* dy, int n, int features, int outputs,
                                 int positions, int accumulate, global float* dWeight) {
  const int i = get_global_id(0);
  if (i >= outputs * features) return;
  const int f = i % features, o = i / features;
  float s = 0.0f;
  for (int b = 0; b < n; ++b)
    for (int p = 0; p < positions; ++p)
      s += dy[(b * outputs + o) * positions + p] * x[(b * features + f) * positions + p];
  dWeight[i] = accumulate ? dWeight[i] + s : s;
}

kernel void nn_dense_bias_grad(global const float* dy, int n, int outputs, int positions, int accumulate,
                               global float* dBias) {
  const int o = get_global_id(0);
  if (o >= outputs) return;
  float s = 0.0f;
  for (int b = 0; b < n; ++b)
    for (int p = 0; p < positions; ++p) s += dy[(b * outputs + o) * positions + p];
  dBias[o] = accumulate ? dBias[o] + s : s;
}
