#include "host/nn/gemm.hpp"

#include "host/core/errors.hpp"

namespace tuv {

namespace {
constexpr size_t kPackLocal = 64;

int checkedInt(int64_t n, const char* what) {
  if (n < 0 || n > std::numeric_limits<int>::max()) throw Error(std::string("gemm: ") + what + " out of range");
  return static_cast<int>(n);
}

void checkPacked(const Tensor& packed, size_t floats, const char* what) {
  if (packed.count() < floats) throw Error(std::string("gemm: packed ") + what + " too small");
}

// Whether a PoCL CPU device compiles for AVX-512: the LLVM CPU is in its name ("pthread-
// skylake-avx512-..."), and PoCL reports 16-float vectors for every x86 CPU it runs on.
bool avx512Cpu(const DeviceInfo& device) {
  static const char* const cpus[] = {"avx512",        "cascadelake",   "cooperlake", "cannonlake",
                                     "icelake",       "tigerlake",     "rocketlake", "sapphirerapids",
                                     "graniterapids", "emeraldrapids", "znver4",     "znver5",
                                     "knl",           "knm",           "x86-64-v4"};
  for (const char* cpu : cpus)
    if (device.name.find(cpu) != std::string::npos) return true;
  return false;
}

// The untuned tile: as many accumulators as the vector registers allow beside the B vectors and
// the broadcast A value, with B's vectors in native width. AVX-512 (32 of 16 floats): 8 x 3
// vectors, 24 accumulators (measured best on the Xeon). AVX/AVX2 (16 of 8): 6 x 2, the classic
// 6 x 16 kernel; a 16-float vector there is two registers, and 8 x 3 of them spilled (0.5x PyTorch).
GemmTile untunedTile(const DeviceInfo& device) {
  GemmTile t;
  if (device.type != "cpu") return t;
  const bool pocl = device.platform.find("Portable Computing Language") != std::string::npos;
  const unsigned width = pocl ? (avx512Cpu(device) ? 16 : device.floatVector >= 8 ? 8 : 4) : device.floatVector;
  if (width >= 16) return t;
  t.vector = width >= 8 ? 8 : 4;
  t.rows = 6;
  t.vectors = 2;
  return t;
}
}  // namespace

TunableFamily gemmTuning(const DeviceInfo& device) {
  const GemmTile t = untunedTile(device);
  return {"gemm",
          {{"TILE_ROWS", t.rows, {2, 3, 4, 5, 6, 7, 8, 10, 12, 14, 16}},
           {"TILE_VECTORS", t.vectors, {1, 2, 3, 4}},
           {"VECTOR", t.vector, {4, 8, 16}},
           {"GROUPS", t.groups, {1, 2, 4, 8, 16, 32, 64}}}};
}

GemmTile GemmTile::of(const DeviceInfo& device) {
  const TunedValues v = tunedValues(device, gemmTuning(device));
  GemmTile t;
  t.rows = static_cast<int>(v.at("TILE_ROWS"));
  t.vectors = static_cast<int>(v.at("TILE_VECTORS"));
  t.vector = static_cast<int>(v.at("VECTOR"));
  t.groups = static_cast<int>(v.at("GROUPS"));
  return t;
}

std::string GemmTile::buildOptions() const {
  return tuv::buildOptions({{"TILE_ROWS", rows}, {"TILE_VECTORS", vectors}, {"VECTOR", vector}});
}

MatrixView MatrixView::rowMajor(const cl::Buffer& buffer, int64_t cols, int64_t offset) {
  MatrixView v;
  v.buffer = &buffer;
  v.offset = offset;
  v.row = cols;
  return v;
}

MatrixView MatrixView::transposeOf(const cl::Buffer& buffer, int64_t cols, int64_t offset) {
  MatrixView v;
  v.buffer = &buffer;
  v.offset = offset;
  v.row = 1;
  v.col = cols;
  return v;
}

MatrixView MatrixView::channelsByPixels(const cl::Buffer& buffer, int64_t channels, int64_t pixels, int64_t first) {
  MatrixView v;
  v.buffer = &buffer;
  v.offset = first * channels * pixels;
  v.row = pixels;
  v.group = pixels;
  v.groupStride = channels * pixels;
  return v;
}

MatrixView MatrixView::pixelsByChannels(const cl::Buffer& buffer, int64_t channels, int64_t pixels, int64_t first) {
  MatrixView v;
  v.buffer = &buffer;
  v.offset = first * channels * pixels;
  v.row = 1;
  v.rowGroup = pixels;
  v.rowGroupStride = channels * pixels;
  v.col = pixels;
  return v;
}

cl_uint setViewArgs(cl::Kernel& kernel, cl_uint index, const MatrixView& view) {
  for (int64_t value :
       {view.offset, view.row, view.rowGroup, view.rowGroupStride, view.col, view.group, view.groupStride})
    kernel.setArg(index++, static_cast<cl_long>(value));
  return index;
}

PackedGemm::PackedGemm(TensorPool& pool) : pool_(pool), tile_(GemmTile::of(pool.device().info())) {
  Device& d = pool.device();
  const std::string build = tile_.buildOptions();
  packRows_ = d.kernel("nn_gemm.cl", "nn_pack_rows", build);
  packPanels_ = d.kernel("nn_gemm.cl", "nn_pack_panels", build);
  multiply_ = d.kernel("nn_gemm.cl", "nn_gemm_packed", build);
  copy_ = d.kernel("nn_gemm.cl", "nn_copy", build);
}

size_t PackedGemm::packedRows(int64_t rows, int64_t depth) const {
  return static_cast<size_t>(tile_.rowGroups(rows) * depth * tile_.rows);
}

size_t PackedGemm::packedPanels(int64_t depth, int64_t cols) const { return tile_.packedPanels(depth, cols); }

// Both packings: one work-item per (k, tile) of a depth x tiles grid; `extent` is the rows of A
// or the columns of B.
void PackedGemm::pack(cl::Kernel& kernel, const MatrixView& view, int64_t depth, int64_t extent, int64_t tiles,
                      Tensor& packed) {
  if (extent == 0 || depth == 0) return;
  kernel.setArg(0, *view.buffer);
  setArgsFrom(kernel, setViewArgs(kernel, 1, view), checkedInt(extent, "size"), checkedInt(depth, "depth"),
              packed.buffer());
  launch2d(pool_.device().queue(), kernel, static_cast<size_t>(depth), static_cast<size_t>(tiles), kPackLocal, 1);
}

void PackedGemm::packRows(const MatrixView& a, int64_t rows, int64_t depth, Tensor& packed) {
  checkPacked(packed, packedRows(rows, depth), "rows");
  pack(packRows_, a, depth, rows, tile_.rowGroups(rows), packed);
}

void PackedGemm::packPanels(const MatrixView& b, int64_t depth, int64_t cols, Tensor& packed) {
  checkPacked(packed, packedPanels(depth, cols), "panels");
  pack(packPanels_, b, depth, cols, tile_.panels(cols), packed);
}

int64_t PackedGemm::workGroups(int64_t rows, int64_t cols) const { return tile_.workGroups(rows, cols); }

cl_uint PackedGemm::setMultiplyArgs(cl::Kernel& kernel, int64_t rows, int64_t cols, int64_t depth, const Tensor& a,
                                    const Tensor& packedB, const MatrixView& c, const Tensor* bias, bool accumulate) {
  checkPacked(packedB, packedPanels(depth, cols), "panels");
  const cl_uint next = setArgsFrom(kernel, 0, checkedInt(rows, "rows"), checkedInt(cols, "columns"),
                                   checkedInt(depth, "depth"), a.buffer(), packedB.buffer(), *c.buffer);
  // An unused bias argument still needs a buffer: A stands in.
  return setArgsFrom(kernel, setViewArgs(kernel, next, c), bias ? bias->buffer() : a.buffer(), bias ? 1 : 0,
                     accumulate ? 1 : 0);
}

void PackedGemm::multiply(int64_t rows, int64_t cols, int64_t depth, const Tensor& packedA, const Tensor& packedB,
                          const MatrixView& c, const Tensor* bias, bool accumulate) {
  checkPacked(packedA, packedRows(rows, depth), "rows");
  setMultiplyArgs(multiply_, rows, cols, depth, packedA, packedB, c, bias, accumulate);
  launchMultiply(multiply_, rows, cols);
}

void PackedGemm::launchMultiply(cl::Kernel& kernel, int64_t rows, int64_t cols, int slices) {
  if (rows == 0 || cols == 0) return;
  const size_t groups = static_cast<size_t>(tile_.rowGroups(rows));
  launch3d(pool_.device().queue(), kernel, static_cast<size_t>(tile_.panels(cols)), groups, static_cast<size_t>(slices),
           1, std::min(groups, static_cast<size_t>(tile_.groups)));
}

void PackedGemm::copy(const MatrixView& src, int64_t rows, int64_t cols, Tensor& dst, bool accumulate, int slices,
                      int64_t sliceStride) {
  if (dst.count() < static_cast<size_t>(rows * cols)) throw Error("gemm: copy's destination too small");
  if (rows == 0 || cols == 0) return;
  copy_.setArg(0, *src.buffer);
  setArgsFrom(copy_, setViewArgs(copy_, 1, src), slices, static_cast<cl_long>(sliceStride), checkedInt(rows, "rows"),
              checkedInt(cols, "columns"), accumulate ? 1 : 0, dst.buffer());
  launch2d(pool_.device().queue(), copy_, static_cast<size_t>(cols), static_cast<size_t>(rows), kPackLocal, 1);
}

}  // namespace tuv
