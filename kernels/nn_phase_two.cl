// Phase 2's mask (host/networks/phase_two.cpp): fake[b, c, p] = 0 wherever all `channels`
// channels of real[b, ., p] are <= 0 (the official get_mask: any channel > 0), else left as is.
// One work-item per (b, p) of count = B x plane.
kernel void nn_mask_by_real(global const float* real, int channels, int plane, int count, global float* fake) {
  const int i = get_global_id(0);
  if (i >= count) return;
  const int b = i / plane, p = i % plane;
  global const float* r = real + (long)b * channels * plane + p;
  bool any = false;
  for (int c = 0; c < channels; ++c) any = any || r[(long)c * plane] > 0.0f;
  if (any) return;
  global float* f = fake + (long)b * channels * plane + p;
  for (int c = 0; c < channels; ++c) f[(long)c * plane] = 0.0f;
}
