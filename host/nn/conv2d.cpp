#include "host/nn/conv2d.hpp"

#include <clblast.h>

#include "host/core/errors.hpp"
#include "host/nn/gemm.hpp"
#include "host/nn/init.hpp"
#include "host/nn/layer_shapes.hpp"

namespace tuv {

namespace {
constexpr size_t kLocal = 64;
// dW's product is cut into depth slices until it has this many work-groups (a few per core on
// a 16-core CPU), each slice at least kMinSliceDepth pixels deep.
constexpr int64_t kMinWorkGroups = 32;
constexpr int64_t kMinSliceDepth = 1024;
// dW's sums depend on its chunks of images and its slices of pixels: both are chosen with one
// fixed tile, not the device's (GemmTile::of), so that every device's tile gives the same bits.
const GemmTile kShapeTile{};

void checkClBlast(clblast::StatusCode status, const char* what) {
  if (status != clblast::StatusCode::kSuccess)
    throw Error(std::string("conv2d: clBLAST ") + what + " failed with status " +
                std::to_string(static_cast<int>(status)));
}

ConvAlgorithm resolve(ConvAlgorithm algorithm, const Device& device) {
  if (algorithm != ConvAlgorithm::Auto) return algorithm;
  return device.info().type == "cpu" ? ConvAlgorithm::Packed : ConvAlgorithm::ClBlast;
}
}  // namespace

const char* convAlgorithmName(ConvAlgorithm algorithm) {
  switch (algorithm) {
    case ConvAlgorithm::Packed:
      return "packed";
    case ConvAlgorithm::ClBlast:
      return "clblast";
    default:
      return "auto";
  }
}

struct Conv2d::Geometry {
  int n = 0, h = 0, w = 0, oh = 0, ow = 0;
  int64_t plane = 0;  // output pixels per image
  int64_t rows = 0;   // C K K
  int chunk = 1;      // images per chunk of the packed path
};

Conv2d::Conv2d(TensorPool& pool, const Conv2dShape& shape, const ConvOptions& options)
    : pool_(pool),
      shape_(shape),
      algorithm_(resolve(options.algorithm, pool.device())),
      columnBudget_(options.columnBudget),
      gemm_(pool) {
  if (shape.inChannels < 1 || shape.outChannels < 1 || shape.kernel < 1 || shape.stride < 1 || shape.pad < 0)
    throw Error("conv2d: channels, kernel and stride must be at least 1 and the padding at least 0");
  weight = Tensor(pool, {shape.outChannels, shape.inChannels, shape.kernel, shape.kernel});
  dWeight = Tensor(pool, weight.shape());
  bias = Tensor(pool, {shape.outChannels});
  dBias = Tensor(pool, bias.shape());
  bias.upload(std::vector<float>(bias.count(), 0.0f));
  dBias.upload(std::vector<float>(bias.count(), 0.0f));
  Device& d = pool.device();
  const std::string build = gemm_.tile().buildOptions();
  im2colPanels_ = d.kernel("nn_conv.cl", "nn_im2col_panels", build);
  col2im_ = d.kernel("nn_conv.cl", "nn_col2im", build);
  biasPartial_ = d.kernel("nn_conv.cl", "nn_bias_partial", build);
  biasGradient_ = d.kernel("nn_conv.cl", "nn_bias_gradient", build);
  addBias_ = d.kernel("nn_conv.cl", "nn_add_bias", build);
  pad_ = d.kernel("nn_conv.cl", "nn_pad", build);
  implicit_ = d.kernel("nn_conv.cl", "nn_conv_implicit", build);
  weightGradient_ = d.kernel("nn_conv.cl", "nn_conv_weight_gradient", build);
}

void Conv2d::initialise(uint64_t seed, double slope) {
  weight.upload(heNormal(weight.shape(), shape_.columnRows(), slope, seed).data);
  bias.upload(std::vector<float>(bias.count(), 0.0f));
}

std::vector<Tensor*> Conv2d::parameters() {
  if (shape_.bias) return {&weight, &bias};
  return {&weight};
}

std::vector<Tensor*> Conv2d::gradients() {
  if (shape_.bias) return {&dWeight, &dBias};
  return {&dWeight};
}

Conv2d::Geometry Conv2d::geometryOf(const Tensor& x) const {
  const Nchw s = nchwOf(x, "conv2d", "input");
  if (s.c != shape_.inChannels)
    throw Error("conv2d: input of shape " + shapeText(x.shape()) + " has not " + std::to_string(shape_.inChannels) +
                " channels");
  Geometry g;
  g.n = s.n;
  g.h = s.h;
  g.w = s.w;
  if (s.h + 2 * shape_.pad < shape_.kernel || s.w + 2 * shape_.pad < shape_.kernel)
    throw Error("conv2d: input of shape " + shapeText(x.shape()) + " is smaller than the kernel");
  g.oh = shape_.outputSize(s.h);
  g.ow = shape_.outputSize(s.w);
  g.plane = int64_t(g.oh) * g.ow;
  g.rows = shape_.columnRows();
  const size_t perImage = kShapeTile.packedPanels(g.rows, g.plane) * sizeof(float);
  g.chunk = static_cast<int>(std::clamp<size_t>(columnBudget_ / std::max<size_t>(perImage, 1), 1, std::max(g.n, 1)));
  if (g.rows * g.plane * std::max(g.n, 1) >= INT_MAX || g.rows * g.plane * g.chunk >= INT_MAX)
    throw Error("conv2d: input of shape " + shapeText(x.shape()) + " is too large for the kernels' int indices");
  return g;
}

std::vector<int64_t> Conv2d::outputShape(const Tensor& x) const {
  const Geometry g = geometryOf(x);
  return {g.n, shape_.outChannels, g.oh, g.ow};
}

void Conv2d::forward(const Tensor& x, Tensor& y) {
  const Geometry g = geometryOf(x);
  requireShape(y, {g.n, shape_.outChannels, g.oh, g.ow}, "conv2d", "output");
  if (g.n == 0) return;
  if (algorithm_ == ConvAlgorithm::Packed)
    forwardPacked(x, y, g);
  else
    forwardClBlast(x, y, g);
}

void Conv2d::backward(const Tensor& x, const Tensor& dy, Tensor* dx, GradientMode mode) {
  const Geometry g = geometryOf(x);
  requireShape(dy, {g.n, shape_.outChannels, g.oh, g.ow}, "conv2d", "output gradient");
  if (dx) requireShape(*dx, x.shape(), "conv2d", "input gradient");
  const bool accumulate = mode == GradientMode::Accumulate;
  if (g.n == 0) return;
  if (shape_.bias) biasGradient(dy, g, accumulate);
  if (algorithm_ == ConvAlgorithm::Packed)
    backwardPacked(x, dy, dx, accumulate, g);
  else
    backwardClBlast(x, dy, dx, accumulate, g);
}

void Conv2d::biasGradient(const Tensor& dy, const Geometry& g, bool accumulate) {
  const int co = shape_.outChannels;
  Tensor partial(pool_, {int64_t(g.n) * co});
  setArgs(biasPartial_, dy.buffer(), g.n, co, static_cast<int>(g.plane), partial.buffer());
  launch(pool_.device().queue(), biasPartial_, size_t(g.n) * co, kLocal);
  setArgs(biasGradient_, partial.buffer(), g.n, co, accumulate ? 1 : 0, dBias.buffer());
  launch(pool_.device().queue(), biasGradient_, co, kLocal);
}

namespace {
size_t tiles(int64_t n, int64_t tile) { return static_cast<size_t>((n + tile - 1) / tile); }
}  // namespace

// What the column kernels sample (nn_conv.cl's GEOMETRY): a tensor of c x h x w per image, the
// kernel, stride and padding, and the output size.
struct Conv2d::Sampling {
  int c, h, w, k, s, p, oh, ow;
  int64_t rows() const { return int64_t(c) * k * k; }
  int64_t plane() const { return int64_t(oh) * ow; }
  Sampling padded() const { return {c, h + 2 * p, w + 2 * p, k, s, 0, oh, ow}; }
};

// The forward's: x through the layer's kernel.
Conv2d::Sampling Conv2d::forwardSampling(const Geometry& g) const {
  return {shape_.inChannels, g.h, g.w, shape_.kernel, shape_.stride, shape_.pad, g.oh, g.ow};
}

// dx at stride 1 is a convolution too: of dy, padded by K - 1 - P, with the kernel flipped and
// its channels swapped (inputGradientWeights).
Conv2d::Sampling Conv2d::inputGradientSampling(const Geometry& g) const {
  return {shape_.outChannels, g.oh, g.ow, shape_.kernel, 1, shape_.kernel - 1 - shape_.pad, g.h, g.w};
}

bool Conv2d::inputGradientIsConvolution() const { return shape_.stride == 1 && shape_.pad <= shape_.kernel - 1; }

// W'(c, (o, q)) = W(o, c, K K - 1 - q): the weights of that convolution, as a view.
MatrixView Conv2d::inputGradientWeights() const {
  const int64_t taps = int64_t(shape_.kernel) * shape_.kernel;
  MatrixView v;
  v.buffer = &weight.buffer();
  v.offset = taps - 1;
  v.row = taps;
  v.col = -1;
  v.group = taps;
  v.groupStride = shape_.inChannels * taps;
  return v;
}

cl_uint Conv2d::setSamplingArgs(cl::Kernel& kernel, cl_uint index, const Sampling& s) {
  for (int value : {s.c, s.h, s.w, s.k, s.s, s.p, s.oh, s.ow}) kernel.setArg(index++, value);
  return index;
}

// The images [first, first + images) of `source` sampled by `s`: zero-padded into `padded` first
// when s pads (then the column kernels need no bounds checks); returns what to read and how.
std::pair<const cl::Buffer*, Conv2d::Sampling> Conv2d::padChunk(const Tensor& source, int first, int images,
                                                                const Sampling& s, Tensor& padded) {
  if (s.p == 0) return {&source.buffer(), s};
  const Sampling p = s.padded();
  const int rows = images * p.c * p.h;
  if (padded.count() < size_t(rows) * p.w) padded = Tensor(pool_, {int64_t(rows) * p.w});
  setArgs(pad_, source.buffer(), first, rows, s.c, s.h, s.w, s.p, padded.buffer());
  launch(pool_.device().queue(), pad_, rows, kLocal);
  return {&padded.buffer(), p};
}

// A column kernel (nn_im2col_panels or _rows) over the chunk: input, first image, columns,
// sampling, output, on an n0 x n1 grid.
void Conv2d::runColumnKernel(cl::Kernel& kernel, const cl::Buffer& in, int first, int cols, const Sampling& s,
                             const cl::Buffer& out, size_t n0, size_t n1) {
  setArgs(kernel, in, first, cols);
  kernel.setArg(setSamplingArgs(kernel, 3, s), out);
  launch2d(pool_.device().queue(), kernel, n0, n1, kLocal, 1);
}

// The columns of images [first, first + images) of `source` into `columns` (panels).
void Conv2d::columnsOf(const Tensor& source, const Sampling& s, int first, int images, Tensor& padded,
                       Tensor& columns) {
  const int cols = static_cast<int>(images * s.plane());
  const auto [in, sampled] = padChunk(source, first, images, s, padded);
  runColumnKernel(im2colPanels_, *in, in == &source.buffer() ? first : 0, cols, sampled, columns.buffer(), s.rows(),
                  tiles(cols, gemm_.tile().panel()));
}

// out = W' columns(source) (+ bias), chunk by chunk; W' is packed (rows x s.rows()). At stride
// 1 with output rows of whole vectors the GEMM reads the padded source itself (nn_conv_implicit).
void Conv2d::convolvePacked(const Tensor& source, const Sampling& s, int images, const Tensor& packedW, int64_t rows,
                            Tensor& out, const Tensor* outBias, int chunk) {
  const bool implicit = s.s == 1 && s.ow % gemm_.tile().vector == 0;
  Tensor columns, padded;
  if (!implicit) columns = Tensor(pool_, {int64_t(gemm_.packedPanels(s.rows(), chunk * s.plane()))});
  for (int first = 0; first < images; first += chunk) {
    const int n = std::min(chunk, images - first);
    const int64_t cols = n * s.plane();
    const MatrixView view = MatrixView::channelsByPixels(out.buffer(), rows, s.plane(), first);
    if (!implicit) {
      columnsOf(source, s, first, n, padded, columns);
      gemm_.multiply(rows, cols, s.rows(), packedW, columns, view, outBias, false);
      continue;
    }
    const auto [in, p] = padChunk(source, first, n, s, padded);
    const cl_uint next =
        setArgsFrom(implicit_, 0, static_cast<int>(rows), static_cast<int>(cols), packedW.buffer(), *in,
                    in == &source.buffer() ? first : 0, p.c, p.h, p.w, p.k, p.oh, p.ow, out.buffer());
    setArgsFrom(implicit_, setViewArgs(implicit_, next, view), outBias ? outBias->buffer() : packedW.buffer(),
                outBias ? 1 : 0, 0);
    gemm_.launchMultiply(implicit_, rows, cols);
  }
}

// y = W columns(x) + b.
void Conv2d::forwardPacked(const Tensor& x, Tensor& y, const Geometry& g) {
  const int64_t co = shape_.outChannels;
  Tensor packedW(pool_, {int64_t(gemm_.packedRows(co, g.rows))});
  gemm_.packRows(MatrixView::rowMajor(weight.buffer(), g.rows), co, g.rows, packedW);
  convolvePacked(x, forwardSampling(g), g.n, packedW, co, y, shape_.bias ? &bias : nullptr, g.chunk);
}

// dW's transpose = columns(x) dy^T chunk by chunk (the columns as the forward makes them, taken
// as A in panels), then transposed into dW; dx as a convolution of dy at stride 1, else
// dcol = W^T dy and dx = col2im(dcol).
void Conv2d::backwardPacked(const Tensor& x, const Tensor& dy, Tensor* dx, bool accumulate, const Geometry& g) {
  const int64_t co = shape_.outChannels, chunkCols = g.chunk * g.plane;
  const Sampling fs = forwardSampling(g);
  // dW is a product of few tiles and a long depth (the pixels): the depth is cut into slices for
  // enough work-groups, chosen from the shape alone so that the bits never depend on the device.
  const int64_t groups = kShapeTile.workGroups(g.rows, co);
  const int slices = static_cast<int>(
      std::clamp<int64_t>((kMinWorkGroups + groups - 1) / groups, 1, std::max<int64_t>(1, chunkCols / kMinSliceDepth)));
  const int64_t sliceStride = g.rows * co;
  Tensor padded, dyPanels(pool_, {int64_t(gemm_.packedPanels(chunkCols, co))});
  Tensor dWT(pool_, {slices * sliceStride});
  for (int first = 0; first < g.n; first += g.chunk) {
    const int images = std::min(g.chunk, g.n - first);
    const int64_t cols = images * g.plane;
    const auto [in, p] = padChunk(x, first, images, fs, padded);
    gemm_.packPanels(MatrixView::pixelsByChannels(dy.buffer(), co, g.plane, first), cols, co, dyPanels);
    const cl_uint next = setArgsFrom(weightGradient_, 0, static_cast<int>(g.rows), static_cast<int>(co),
                                     static_cast<int>(cols), dyPanels.buffer(), *in, in == &x.buffer() ? first : 0, p.c,
                                     p.h, p.w, p.k, p.s, p.oh, p.ow, dWT.buffer());
    setArgsFrom(weightGradient_, setViewArgs(weightGradient_, next, MatrixView::rowMajor(dWT.buffer(), co)),
                dWT.buffer(), 0, first > 0 ? 1 : 0, static_cast<int>((cols + slices - 1) / slices),
                static_cast<cl_long>(sliceStride));
    gemm_.launchMultiply(weightGradient_, g.rows, co, slices);
  }
  gemm_.copy(MatrixView::transposeOf(dWT.buffer(), co), co, g.rows, dWeight, accumulate, slices, sliceStride);
  if (!dx) return;
  if (inputGradientIsConvolution()) {
    const Sampling ds = inputGradientSampling(g);
    Tensor packedW(pool_, {int64_t(gemm_.packedRows(shape_.inChannels, ds.rows()))});
    gemm_.packRows(inputGradientWeights(), shape_.inChannels, ds.rows(), packedW);
    const size_t perImage = gemm_.packedPanels(ds.rows(), ds.plane()) * sizeof(float);
    const int chunk = static_cast<int>(std::clamp<size_t>(columnBudget_ / std::max<size_t>(perImage, 1), 1, g.n));
    convolvePacked(dy, ds, g.n, packedW, shape_.inChannels, *dx, nullptr, chunk);
    return;
  }
  Tensor packedWT(pool_, {int64_t(gemm_.packedRows(g.rows, co))});
  gemm_.packRows(MatrixView::transposeOf(weight.buffer(), g.rows), g.rows, co, packedWT);
  Tensor dyByPixels(pool_, {int64_t(gemm_.packedPanels(co, chunkCols))}), dcol(pool_, {g.rows * chunkCols});
  for (int first = 0; first < g.n; first += g.chunk) {
    const int images = std::min(g.chunk, g.n - first);
    const int cols = static_cast<int>(images * g.plane);
    gemm_.packPanels(MatrixView::channelsByPixels(dy.buffer(), co, g.plane, first), co, cols, dyByPixels);
    gemm_.multiply(g.rows, cols, co, packedWT, dyByPixels, MatrixView::rowMajor(dcol.buffer(), cols), nullptr, false);
    const int count = images * shape_.inChannels * g.h * g.w;
    setArgs(col2im_, dcol.buffer(), first, cols, count);
    col2im_.setArg(setSamplingArgs(col2im_, 4, fs), dx->buffer());
    launch(pool_.device().queue(), col2im_, count, kLocal);
  }
}

// clBLAST, image by image: Im2col into [C K K][OH OW], then Gemm, and Col2im for dx.
void Conv2d::forwardClBlast(const Tensor& x, Tensor& y, const Geometry& g) {
  cl_command_queue q = pool_.device().queue()();
  const size_t co = shape_.outChannels, inImage = size_t(shape_.inChannels) * g.h * g.w, outImage = co * g.plane;
  Tensor col(pool_, {g.rows * g.plane});
  for (int n = 0; n < g.n; ++n) {
    checkClBlast(clblast::Im2col<float>(clblast::KernelMode::kCrossCorrelation, shape_.inChannels, g.h, g.w,
                                        shape_.kernel, shape_.kernel, shape_.pad, shape_.pad, shape_.stride,
                                        shape_.stride, 1, 1, x.buffer()(), n * inImage, col.buffer()(), 0, &q),
                 "Im2col");
    checkClBlast(clblast::Gemm<float>(clblast::Layout::kRowMajor, clblast::Transpose::kNo, clblast::Transpose::kNo, co,
                                      g.plane, g.rows, 1.0f, weight.buffer()(), 0, g.rows, col.buffer()(), 0, g.plane,
                                      0.0f, y.buffer()(), n * outImage, g.plane, &q),
                 "Gemm");
  }
  if (!shape_.bias) return;
  const int count = static_cast<int>(y.count());
  setArgs(addBias_, y.buffer(), bias.buffer(), shape_.outChannels, static_cast<int>(g.plane), count);
  launch(pool_.device().queue(), addBias_, count, kLocal);
}

void Conv2d::backwardClBlast(const Tensor& x, const Tensor& dy, Tensor* dx, bool accumulate, const Geometry& g) {
  cl_command_queue q = pool_.device().queue()();
  const size_t co = shape_.outChannels, inImage = size_t(shape_.inChannels) * g.h * g.w, outImage = co * g.plane;
  Tensor col(pool_, {g.rows * g.plane});
  if (dx) pool_.device().queue().enqueueFillBuffer(dx->buffer(), 0.0f, 0, dx->bytes());  // Col2im adds
  for (int n = 0; n < g.n; ++n) {
    checkClBlast(clblast::Im2col<float>(clblast::KernelMode::kCrossCorrelation, shape_.inChannels, g.h, g.w,
                                        shape_.kernel, shape_.kernel, shape_.pad, shape_.pad, shape_.stride,
                                        shape_.stride, 1, 1, x.buffer()(), n * inImage, col.buffer()(), 0, &q),
                 "Im2col");
    const float beta = accumulate || n > 0 ? 1.0f : 0.0f;
    checkClBlast(clblast::Gemm<float>(clblast::Layout::kRowMajor, clblast::Transpose::kNo, clblast::Transpose::kYes, co,
                                      g.rows, g.plane, 1.0f, dy.buffer()(), n * outImage, g.plane, col.buffer()(), 0,
                                      g.plane, beta, dWeight.buffer()(), 0, g.rows, &q),
                 "Gemm (dW)");
    if (!dx) continue;
    checkClBlast(clblast::Gemm<float>(clblast::Layout::kRowMajor, clblast::Transpose::kYes, clblast::Transpose::kNo,
                                      g.rows, g.plane, co, 1.0f, weight.buffer()(), 0, g.rows, dy.buffer()(),
                                      n * outImage, g.plane, 0.0f, col.buffer()(), 0, g.plane, &q),
                 "Gemm (dx)");
    checkClBlast(clblast::Col2im<float>(clblast::KernelMode::kCrossCorrelation, shape_.inChannels, g.h, g.w,
                                        shape_.kernel, shape_.kernel, shape_.pad, shape_.pad, shape_.stride,
                                        shape_.stride, 1, 1, col.buffer()(), 0, dx->buffer()(), n * inImage, &q),
                 "Col2im");
  }
}

// --- the reference -----------------------------------------------------------

namespace {
// Calls f(x index, weight index, y index) for every product term of the convolution.
template <class F>
void forEachTerm(int n, int h, int w, const Conv2dShape& s, F&& f) {
  const int oh = s.outputSize(h), ow = s.outputSize(w), k = s.kernel;
  for (int b = 0; b < n; ++b)
    for (int o = 0; o < s.outChannels; ++o)
      for (int oy = 0; oy < oh; ++oy)
        for (int ox = 0; ox < ow; ++ox)
          for (int c = 0; c < s.inChannels; ++c)
            for (int ky = 0; ky < k; ++ky)
              for (int kx = 0; kx < k; ++kx) {
                const int iy = oy * s.stride + ky - s.pad, ix = ox * s.stride + kx - s.pad;
                if (iy < 0 || iy >= h || ix < 0 || ix >= w) continue;
                const size_t xi = ((size_t(b) * s.inChannels + c) * h + iy) * w + ix;
                const size_t wi = ((size_t(o) * s.inChannels + c) * k + ky) * k + kx;
                const size_t yi = ((size_t(b) * s.outChannels + o) * oh + oy) * ow + ox;
                f(xi, wi, yi);
              }
}
}  // namespace

std::vector<double> conv2dReference(const std::vector<double>& x, int n, int h, int w, const Conv2dShape& s,
                                    const std::vector<double>& weight, const std::vector<double>& bias) {
  const size_t plane = size_t(s.outputSize(h)) * s.outputSize(w);
  std::vector<double> y(size_t(n) * s.outChannels * plane, 0.0);
  for (size_t i = 0; i < y.size(); ++i) y[i] = s.bias ? bias[i / plane % s.outChannels] : 0.0;
  forEachTerm(n, h, w, s, [&](size_t xi, size_t wi, size_t yi) { y[yi] += weight[wi] * x[xi]; });
  return y;
}

ConvGradients conv2dBackwardReference(const std::vector<double>& x, int n, int h, int w, const Conv2dShape& s,
                                      const std::vector<double>& weight, const std::vector<double>& dy) {
  const size_t plane = size_t(s.outputSize(h)) * s.outputSize(w);
  ConvGradients g{std::vector<double>(x.size(), 0.0), std::vector<double>(weight.size(), 0.0),
                  std::vector<double>(s.outChannels, 0.0)};
  for (size_t i = 0; i < dy.size(); ++i) g.dBias[i / plane % s.outChannels] += dy[i];
  forEachTerm(n, h, w, s, [&](size_t xi, size_t wi, size_t yi) {
    g.dx[xi] += weight[wi] * dy[yi];
    g.dWeight[wi] += x[xi] * dy[yi];
  });
  if (!s.bias) std::fill(g.dBias.begin(), g.dBias.end(), 0.0);
  return g;
}

}  // namespace tuv
