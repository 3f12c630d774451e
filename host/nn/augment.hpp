#pragma once
// Training data augmentation on the device for the network engine
// (kernels/nn_augment.cl), with the C++ references. What the official code does, in
// 5.model_training/0.training_with_UV.py (the same in 1.training_img_discriminator.py and
// 2.trianing_with_UV_img.py), next_train_batch():
//   - per batch element: a start frame (randint(frames - 3 + 1)) and one crop window
//     (x_start = randint(0, H - 32) rows, y_start = randint(0, W - 32) columns: the last origin,
//     H - 32, is never drawn), shared by the 3 frames of the window and by every sequence cropped
//     (input IUV, reference IUV, RGB);
//   - the "real" temporal triplet for D_t: x = the reference IUV of the start frame (whole), then
//     IUV_1 = f(x), IUV_2 = f(IUV_1) = f(f(x)), the three cropped at that window: (x, f(x),
//     f(f(x))); D_t reads their U, V (temporal_IUV[..., 1:]).
//   - f is one of: scaling (scale_switch > 0.5), else rotation (rotate_switch > 0.5), else a
//     shift (shift_switch > 0.2), else none; the three switches uniform in [0, 1).
//       scaling   x_scale (rows), y_scale (columns) = randint(900, 1100) / 1000, cv.resize with
//                 INTER_AREA to (int(H x_scale), int(W y_scale)), then the centre H x W of it,
//                 or it centred on zeros where smaller;
//       rotation  angle = randint(-2, 2) degrees (-2..1), cv.getRotationMatrix2D about
//                 (randint(0, H/3), randint(0, W)) as OpenCV's (x, y) (sic: the column drawn
//                 from the height), cv.warpAffine INTER_LINEAR, zeros outside;
//       shift     randint(-3, 4) rows and columns, np.roll: it wraps around.
// Interpolation here: U, V as OpenCV interpolates them (INTER_AREA: the exact area average, as
// OpenCV computes it for a pure up- or down-scale; its mixed case, one axis up and one down,
// takes a two-tap shortcut where a footprint spans three pixels, and warpAffine quantises
// positions to 1/32 pixel: here both are exact), I nearest (the official code blends I as
// well, but never reads the triplet's I; a blended part index is no part).
#include <cstdint>
#include <vector>

#include "host/nn/tensor.hpp"

namespace tuv {

constexpr int kIuvChannels = 3;  // an IUV tensor's channels: I (the part), U, V
constexpr int kTripletFrames = 3;

struct CropWindow {
  int source = 0;    // which of the sources
  int y = 0, x = 0;  // the top-left corner (row, column)
};

enum class AffineKind { Identity = 0, Scale = 1, Rotate = 2, Shift = 3 };

struct AffineParams {
  AffineKind kind = AffineKind::Identity;
  double rowScale = 1, colScale = 1;  // Scale: the official x_scale, y_scale; > 0
  double degrees = 0;                 // Rotate: counter-clockwise on screen (OpenCV's angle)
  double centerX = 0, centerY = 0;    // Rotate: about column centerX, row centerY
  int shiftRows = 0, shiftCols = 0;   // Shift: content moves down / right, wrapping around
};

// The ranges f's parameters are drawn from, the official's by default. Each is drawn in whole
// steps as the official's randint: shifts of -shift..shift pixels, scales (1000 - s .. 1000 + s - 1)
// / 1000 with s = scale x 1000, angles of -degrees..degrees - 1. A range of 0 makes its kind the
// identity; the kinds' chances stay the official's.
struct TransformRanges {
  int shift = 3;
  double scale = 0.1;
  int degrees = 2;
};

// One batch element of a training step: the window's start frame and crop, and its f.
struct TripletDraw {
  CropWindow window;  // window.source: the first of the 3 frames
  AffineParams f;
};

// The official draws (above) for `batch` elements from frames x height x width sequences,
// crops of cropHeight x cropWidth, from splitmix64 seeded with `seed`: the same seed gives the
// same draws everywhere. Every parameter of f is drawn, whichever kind is chosen, so the ranges
// change f and nothing else. Error when there are fewer than 3 frames, the crop is larger than
// the frames or a range is negative or not finite (a scale of 1 or more).
std::vector<TripletDraw> drawTriplets(uint64_t seed, int batch, int frames, int height, int width, int cropHeight,
                                      int cropWidth, const TransformRanges& ranges = {});

class Augment {
 public:
  explicit Augment(TensorPool& pool);

  // crops[k] = sources[windows[k].source] from (y, x): sources S x C x H x W, crops K x C x h x w
  // (h, w from crops' shape). Error when a window does not lie inside its source.
  void crop(const Tensor& sources, const std::vector<CropWindow>& windows, Tensor& crops);
  // The 3 frames of each draw's window, frame-major as the generator is run on them:
  // crops[t B + b] = sources[frame_b + t] at b's window; crops 3B x C x h x w.
  void cropTriplets(const Tensor& sources, const std::vector<TripletDraw>& draws, Tensor& crops);
  // out[n] = f[n](iuv[n]); iuv and out N x 3 x H x W (I, U, V), one f per image. Error for
  // NaN or infinite parameters, scales that are not positive or leave no pixel.
  void affine(const Tensor& iuv, const std::vector<AffineParams>& f, Tensor& out);
  // The official real triplets: x = sources[frame_b] (sources S x 3 x H x W, IUV), then
  // (x, f_b(x), f_b(f_b(x))) cropped at b's window, frame-major: triplets 3B x 3 x h x w.
  void realTriplets(const Tensor& sources, const std::vector<TripletDraw>& draws, Tensor& triplets);

 private:
  // crop() into crops [first, first + windows) of `crops`; the windows already checked.
  void cropInto(const Tensor& sources, const std::vector<CropWindow>& windows, Tensor& crops, int first);

  TensorPool& pool_;
  cl::Buffer windows_, params_;  // the uploaded windows and f's, grown on demand
  size_t windowsBytes_ = 0, paramsBytes_ = 0;
  cl::Kernel crop_, affine_;
};

// ----------------------------------------------------------------- references
// shape: the sources' S x C x H x W; crops of h x w, exact copies.
std::vector<float> cropReference(const std::vector<float>& sources, const std::vector<int64_t>& shape,
                                 const std::vector<CropWindow>& windows, int h, int w);
// iuv: N x 3 x H x W, in double.
std::vector<double> affineReference(const std::vector<double>& iuv, int n, int h, int w,
                                    const std::vector<AffineParams>& f);

}  // namespace tuv
