// G's U, V base with temporal context (host/nn/context_mean.cpp holds the C++ reference).
// in: N x frames (parts + 2) x plane, the frames' one-hot parts then U, V each, frame t first.
// A pixel's part in a frame is its largest part channel (the first of equal ones); part 0 is the
// background.

int context_part(global const float* in, int at, int parts, int plane) {
  int best = 0;
  for (int k = 1; k < parts; ++k)
    if (in[at + k * plane] > in[at + best * plane]) best = k;
  return best;
}

// base = the mean U, V over the frames whose part is frame t's (frame t's own where that is the
// background). One work-item per pixel, n = N plane of them.
kernel void nn_context_mean(global const float* in, int frames, int parts, int plane, int n, global float* base) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const int b = i / plane, p = i % plane, frame = (parts + 2) * plane;
  const int first = b * frames * frame + p;
  const int part = context_part(in, first, parts, plane);
  float u = 0, v = 0;
  int count = 0;
  for (int f = 0; f < (part == 0 ? 1 : frames); ++f) {
    const int at = first + f * frame;
    if (f > 0 && context_part(in, at, parts, plane) != part) continue;
    u += in[at + parts * plane];
    v += in[at + (parts + 1) * plane];
    ++count;
  }
  base[(b * 2) * plane + p] = u / count;
  base[(b * 2 + 1) * plane + p] = v / count;
}

// Its backward: each counted frame's U, V gradient += dBase / count (the parts are a choice, not
// a value: no gradient). One work-item per pixel: each writes its own pixel of every frame.
kernel void nn_context_mean_backward(global const float* in, int frames, int parts, int plane, int n,
                                     global const float* dBase, global float* dIn) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const int b = i / plane, p = i % plane, frame = (parts + 2) * plane;
  const int first = b * frames * frame + p;
  const int part = context_part(in, first, parts, plane);
  const int counted = part == 0 ? 1 : frames;
  int count = 0;
  for (int f = 0; f < counted; ++f) count += f == 0 || context_part(in, first + f * frame, parts, plane) == part;
  const float du = dBase[(b * 2) * plane + p] / count, dv = dBase[(b * 2 + 1) * plane + p] / count;
  for (int f = 0; f < counted; ++f) {
    const int at = first + f * frame;
    if (f > 0 && context_part(in, at, parts, plane) != part) continue;
    dIn[at + parts * plane] += du;
    dIn[at + (parts + 1) * plane] += dv;
  }
}
