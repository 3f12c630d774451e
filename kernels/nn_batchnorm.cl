// 2-D batch normalisation of the network engine (host/nn/batchnorm.cpp, which holds the C++
// reference). Channel c's M = N H W values are numbered m = n H W + h W + w and cut into chunks
// of BN_CHUNK; one work-item per (channel, chunk) sums its chunk, then one work-item per channel
// adds the chunks in order: the same bits every run, no atomics.
//   nn_bn_partial_stats   a chunk's mean and sum of squared deviations (two passes over it)
//   nn_bn_finish_stats    the chunks merged (Chan et al.'s pairwise update): mean, 1/sqrt(var +
//                         epsilon) and, in train mode, the running averages moved
//   nn_bn_eval_stats      mean and 1/sqrt(var + epsilon) from the running averages
//   nn_bn_normalize       y = gamma (x - mean) invStd + beta
//   nn_bn_partial_grads   a chunk's sums of dy and of dy (x - mean)
//   nn_bn_finish_grads    per channel: dBeta = sum dy, dGamma = sum dy xhat (kept in `sums` for
//                         the input gradient; written or added to dGamma, dBeta)
//   nn_bn_input_grad      dx = gamma invStd (dy - (sum dy + xhat sum dy xhat) / M) in train mode
//                         (the statistics depend on x), gamma invStd dy in eval mode
#ifndef BN_CHUNK
#error "build nn_batchnorm.cl with the host's options: -DBN_CHUNK"
#endif

// Where value m of channel c lies in an N x C x H x W tensor (plane = H W).
inline int bn_at(int m, int c, int channels, int plane) { return (m / plane * channels + c) * plane + m % plane; }

kernel void nn_bn_partial_stats(global const float* x, int channels, int plane, int count, int chunks,
                                global float* partial) {
  const int g = get_global_id(0);
  if (g >= channels * chunks) return;
  const int c = g / chunks, begin = g % chunks * BN_CHUNK, end = min(begin + BN_CHUNK, count);
  float sum = 0.0f;
  for (int m = begin; m < end; ++m) sum += x[bn_at(m, c, channels, plane)];
  const float mean = sum / (end - begin);
  float squares = 0.0f;
  for (int m = begin; m < end; ++m) {
    const float d = x[bn_at(m, c, channels, plane)] - mean;
    squares += d * d;
  }
  partial[2 * g] = mean;
  partial[2 * g + 1] = squares;
}

kernel void nn_bn_finish_stats(global const float* partial, int channels, int count, int chunks, float epsilon,
                               int update, float decay, global float* mean, global float* invStd,
                               global float* runningMean, global float* runningVar) {
  const int c = get_global_id(0);
  if (c >= channels) return;
  float n = 0.0f, mu = 0.0f, squares = 0.0f;
  for (int k = 0; k < chunks; ++k) {
    const float nk = min(BN_CHUNK, count - k * BN_CHUNK), muk = partial[2 * (c * chunks + k)];
    const float delta = muk - mu, total = n + nk;
    mu += delta * (nk / total);
    squares += partial[2 * (c * chunks + k) + 1] + delta * delta * (n * nk / total);
    n = total;
  }
  const float var = squares / count;
  mean[c] = mu;
  invStd[c] = 1.0f / sqrt(var + epsilon);
  if (!update) return;
  const float unbiased = count > 1 ? squares / (count - 1) : var;
  runningMean[c] = decay * runningMean[c] + (1.0f - decay) * mu;
  runningVar[c] = decay * runningVar[c] + (1.0f - decay) * unbiased;
}

kernel void nn_bn_eval_stats(global const float* runningMean, global const float* runningVar, int channels,
                             float epsilon, global float* mean, global float* invStd) {
  const int c = get_global_id(0);
  if (c >= channels) return;
  mean[c] = runningMean[c];
  invStd[c] = 1.0f / sqrt(runningVar[c] + epsilon);
}

kernel void nn_bn_normalize(global const float* x, global const float* mean, global const float* invStd,
                            global const float* gamma, global const float* beta, int channels, int plane, int n,
                            global float* y) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const int c = i / plane % channels;
  y[i] = gamma[c] * ((x[i] - mean[c]) * invStd[c]) + beta[c];
}

kernel void nn_bn_partial_grads(global const float* x, global const float* dy, global const float* mean, int channels,
                                int plane, int count, int chunks, global float* partial) {
  const int g = get_global_id(0);
  if (g >= channels * chunks) return;
  const int c = g / chunks, begin = g % chunks * BN_CHUNK, end = min(begin + BN_CHUNK, count);
  const float mu = mean[c];
  float sumDy = 0.0f, sumDyX = 0.0f;
  for (int m = begin; m < end; ++m) {
    const int i = bn_at(m, c, channels, plane);
    sumDy += dy[i];
    sumDyX += dy[i] * (x[i] - mu);
  }
  partial[2 * g] = sumDy;
  partial[2 * g + 1] = sumDyX;
}

kernel void nn_bn_finish_grads(global const float* partial, global const float* invStd, int channels, int chunks,
                               int accumulate, global float* sums, global float* dGamma, global float* dBeta) {
  const int c = get_global_id(0);
  if (c >= channels) return;
  float sumDy = 0.0f, sumDyX = 0.0f;
  for (int k = 0; k < chunks; ++k) {
    sumDy += partial[2 * (c * chunks + k)];
    sumDyX += partial[2 * (c * chunks + k) + 1];
  }
  const float sumDyXhat = sumDyX * invStd[c];
  sums[2 * c] = sumDy;
  sums[2 * c + 1] = sumDyXhat;
  dBeta[c] = accumulate ? dBeta[c] + sumDy : sumDy;
  dGamma[c] = accumulate ? dGamma[c] + sumDyXhat : sumDyXhat;
}

kernel void nn_bn_input_grad(global const float* x, global const float* dy, global const float* mean,
                             global const float* invStd, global const float* gamma, global const float* sums,
                             int channels, int plane, int count, int training, int n, global float* dx) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const int c = i / plane % channels;
  const float scale = gamma[c] * invStd[c];
  if (!training) {
    dx[i] = scale * dy[i];
    return;
  }
  const float xhat = (x[i] - mean[c]) * invStd[c];
  dx[i] = scale * (dy[i] - (sums[2 * c] + xhat * sums[2 * c + 1]) / count);
}
