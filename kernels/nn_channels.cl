// Channel layout operations of the network engine (host/nn/channels.cpp, host/nn/onehot.cpp,
// which hold the C++ references). Tensors are N x C x H x W; plane = H W.

// Channels [from, from + channels) of src (srcChannels in all) into [to, to + channels) of dst;
// one work-item per copied value, n = N channels plane of them.
kernel void nn_copy_channels(global const float* src, int srcChannels, int from, global float* dst, int dstChannels,
                             int to, int channels, int plane, int n) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const int p = i % plane, c = i / plane % channels, b = i / plane / channels;
  dst[(b * dstChannels + to + c) * plane + p] = src[(b * srcChannels + from + c) * plane + p];
}

// y[b, k, p] = (index[b, 0, p] == k): any value other than 0..classes-1 (a fraction, out of range,
// NaN) compares equal to no k and leaves its pixel all zeros. One work-item per output value.
kernel void nn_one_hot(global const float* index, int classes, int plane, int n, global float* y) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const int p = i % plane, k = i / plane % classes, b = i / plane / classes;
  y[i] = index[b * plane + p] == (float)k ? 1.0f : 0.0f;
}
