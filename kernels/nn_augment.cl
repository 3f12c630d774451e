// Training data augmentation (host/nn/augment.hpp says what the official code does; the C++
// references are in host/nn/augment.cpp). Tensors NCHW.
//   nn_crop     crops of h x w at uploaded windows (source, y, x), one work-item per value
//   nn_affine   one f per image of an IUV tensor (I, U, V): I nearest, U and V interpolated;
//               one work-item per pixel
#pragma OPENCL FP_CONTRACT OFF

#if !defined(CROP_FIELDS) || !defined(AFFINE_FIELDS) || !defined(IUV_CHANNELS) || !defined(AFFINE_SCALE) || \
    !defined(AFFINE_ROTATE) || !defined(AFFINE_SHIFT)
#error "build nn_augment.cl with the host's options (host/nn/augment.cpp, augmentBuildOptions)"
#endif

// crops [first, ...) of dst from src (S x channels x height x width); values = the crops' count.
kernel void nn_crop(global const float* src, int channels, int height, int width, global const int* windows, int h,
                    int w, int values, int first, global float* dst) {
  const int i = get_global_id(0);
  if (i >= values) return;
  const int x = i % w, y = i / w % h, c = i / (w * h) % channels, k = i / (w * h * channels);
  global const int* win = windows + CROP_FIELDS * k;
  dst[first * channels * h * w + i] = src[((win[0] * channels + c) * height + win[1] + y) * width + win[2] + x];
}

// One axis of INTER_AREA: output index r of a resize of `length` to `scaled` covers the source
// [r length / scaled, (r + 1) length / scaled): pixels first..last, the first from `from`, the
// last up to `to` (fractions, exact but for one rounding), each weighed by its overlap times
// scaled / length.
typedef struct {
  int first, last;
  float from, to, norm;
} Box;

inline Box boxOf(int r, int length, int scaled) {
  Box b;
  const int begin = r * length, end = (r + 1) * length;
  b.first = begin / scaled;
  b.from = (float)(begin % scaled) / (float)scaled;
  b.last = end / scaled;
  b.to = (float)(end % scaled) / (float)scaled;
  if (end % scaled == 0) {  // ends on a pixel's edge: the last one is the pixel before
    b.last -= 1;
    b.to = 1.0f;
  }
  b.norm = (float)scaled / (float)length;
  return b;
}

inline float boxWeight(const Box* b, int k) {
  return ((k == b->last ? b->to : 1.0f) - (k == b->first ? b->from : 0.0f)) * b->norm;
}

// The official scaling (cv.resize INTER_AREA, then the centre crop or zero padding): output
// (y, x) reads the resize at (y + f[2], x + f[4]) of a resize to f[1] x f[3].
inline void scaled(global const float* in, global const float* f, int height, int width, int y, int x, float* iuv) {
  const int rows = (int)f[1], cols = (int)f[3], r = y + (int)f[2], s = x + (int)f[4];
  const int plane = height * width;
  if (r < 0 || r >= rows || s < 0 || s >= cols) {
    for (int c = 0; c < IUV_CHANNELS; ++c) iuv[c] = 0.0f;
    return;
  }
  // I: the pixel under the footprint's centre, (r + 1/2) length / scaled.
  iuv[0] = in[((2 * r + 1) * height / (2 * rows)) * width + (2 * s + 1) * width / (2 * cols)];
  const Box by = boxOf(r, height, rows), bx = boxOf(s, width, cols);
  for (int c = 1; c < IUV_CHANNELS; ++c) {
    float sum = 0.0f;
    for (int k = by.first; k <= by.last; ++k) {
      float row = 0.0f;
      for (int l = bx.first; l <= bx.last; ++l) row += boxWeight(&bx, l) * in[c * plane + k * width + l];
      sum += boxWeight(&by, k) * row;
    }
    iuv[c] = sum;
  }
}

inline float pixelOrZero(global const float* channel, int height, int width, int y, int x) {
  return y >= 0 && y < height && x >= 0 && x < width ? channel[y * width + x] : 0.0f;
}

// The official rotation (cv.warpAffine of getRotationMatrix2D, zeros outside): output (y, x)
// reads the source at the inverse rotation's position, (x, y) displaced by (ox, oy). f[1] =
// cos - 1, f[2] = sin, (f[3], f[4]) the centre (column, row). The displacement is split into
// whole pixels and a fraction apart from (x, y): its rounding is that of a few pixels, not of
// the position (a zero angle reads (x, y) exactly).
inline void rotated(global const float* in, global const float* f, int height, int width, int y, int x, float* iuv) {
  const float dx = (float)x - f[3], dy = (float)y - f[4];
  const float ox = f[1] * dx - f[2] * dy, oy = f[2] * dx + f[1] * dy;
  const int plane = height * width;
  iuv[0] = pixelOrZero(in, height, width, y + (int)floor(oy + 0.5f), x + (int)floor(ox + 0.5f));
  const float ix = floor(ox), iy = floor(oy);
  const int x0 = x + (int)ix, y0 = y + (int)iy;
  const float fx = ox - ix, fy = oy - iy;
  for (int c = 1; c < IUV_CHANNELS; ++c) {
    global const float* ch = in + c * plane;
    const float top =
        (1.0f - fx) * pixelOrZero(ch, height, width, y0, x0) + fx * pixelOrZero(ch, height, width, y0, x0 + 1);
    const float bottom =
        (1.0f - fx) * pixelOrZero(ch, height, width, y0 + 1, x0) + fx * pixelOrZero(ch, height, width, y0 + 1, x0 + 1);
    iuv[c] = (1.0f - fy) * top + fy * bottom;
  }
}

// params per image: kind, then (scale) rows, row offset, columns, column offset; (rotate) cos - 1,
// sin, centre column, centre row; (shift) rows and columns in [0, H) and [0, W).
kernel void nn_affine(global const float* src, global const float* params, int height, int width, int pixels,
                      global float* dst) {
  const int i = get_global_id(0);
  if (i >= pixels) return;
  const int plane = height * width, n = i / plane, q = i % plane, y = q / width, x = q % width;
  global const float* f = params + AFFINE_FIELDS * n;
  global const float* in = src + n * IUV_CHANNELS * plane;
  const int kind = (int)f[0];
  float iuv[IUV_CHANNELS];
  if (kind == AFFINE_SCALE) {
    scaled(in, f, height, width, y, x, iuv);
  } else if (kind == AFFINE_ROTATE) {
    rotated(in, f, height, width, y, x, iuv);
  } else {
    // np.roll: output (y, x) is the source at (y - rows, x - columns), wrapping around.
    const int from =
        kind == AFFINE_SHIFT ? ((y - (int)f[1] + height) % height) * width + (x - (int)f[2] + width) % width : q;
    for (int c = 0; c < IUV_CHANNELS; ++c) iuv[c] = in[c * plane + from];
  }
  for (int c = 0; c < IUV_CHANNELS; ++c) dst[n * IUV_CHANNELS * plane + c * plane + q] = iuv[c];
}
