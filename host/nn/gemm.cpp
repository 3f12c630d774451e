#include "host/nn/gemm.hpp"

#include "host/core/errors.hpp"

namespace tuv {

namespace {
constexpr size_t kPackLocal = 64;
// Row groups per work-group of the multiply: they share one column panel in cache.
constexpr size_t kGroupsPerWorkGroup = 16;  // 1.18x over 8 at 128 x 2064 x 6272 on PoCL

int64_t groupsOf(int64_t rows) { return (rows + kGemmTileRows - 1) / kGemmTileRows; }
int64_t panelsOf(int64_t cols) { return (cols + kGemmPanel - 1) / kGemmPanel; }

int checkedInt(int64_t n, const char* what) {
  if (n < 0 || n > std::numeric_limits<int>::max()) throw Error(std::string("gemm: ") + what + " out of range");
  return static_cast<int>(n);
}

void checkPacked(const Tensor& packed, size_t floats, const char* what) {
  if (packed.count() < floats) throw Error(std::string("gemm: packed ") + what + " too small");
}
}  // namespace

std::string gemmBuildOptions() {
  return buildOptions({{"TILE_ROWS", kGemmTileRows}, {"TILE_VECTORS", kGemmTileVectors}, {"VECTOR", kGemmVector}});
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

PackedGemm::PackedGemm(TensorPool& pool) : pool_(pool) {
  Device& d = pool.device();
  packRows_ = d.kernel("nn_gemm.cl", "nn_pack_rows", gemmBuildOptions());
  packPanels_ = d.kernel("nn_gemm.cl", "nn_pack_panels", gemmBuildOptions());
  multiply_ = d.kernel("nn_gemm.cl", "nn_gemm_packed", gemmBuildOptions());
  copy_ = d.kernel("nn_gemm.cl", "nn_copy", gemmBuildOptions());
}

size_t PackedGemm::packedRows(int64_t rows, int64_t depth) {
  return static_cast<size_t>(groupsOf(rows) * depth * kGemmTileRows);
}

size_t PackedGemm::packedPanels(int64_t depth, int64_t cols) {
  return static_cast<size_t>(panelsOf(cols) * depth * kGemmPanel);
}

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
  pack(packRows_, a, depth, rows, groupsOf(rows), packed);
}

void PackedGemm::packPanels(const MatrixView& b, int64_t depth, int64_t cols, Tensor& packed) {
  checkPacked(packed, packedPanels(depth, cols), "panels");
  pack(packPanels_, b, depth, cols, panelsOf(cols), packed);
}

int64_t PackedGemm::workGroups(int64_t rows, int64_t cols) {
  const int64_t groups = groupsOf(rows);
  return panelsOf(cols) * ((groups + int64_t(kGroupsPerWorkGroup) - 1) / int64_t(kGroupsPerWorkGroup));
}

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
  const size_t groups = static_cast<size_t>(groupsOf(rows));
  launch3d(pool_.device().queue(), kernel, static_cast<size_t>(panelsOf(cols)), groups, static_cast<size_t>(slices), 1,
           std::min(groups, kGroupsPerWorkGroup));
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
