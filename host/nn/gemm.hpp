#pragma once
// The packed GEMM of the network engine (kernels/nn_gemm.cl): C (+)= A B (+ bias),
// with A packed into row groups and B into column panels first, so that the multiply reads
// memory in order and keeps its tile in registers. It is what Conv2d runs on CPU devices, where
// it measures several times faster than clBLAST's untuned kernels (`tuv bench`, conv_packed against conv_clblast).
#include <cstdint>
#include <limits>
#include <string>

#include "host/nn/tensor.hpp"
#include "host/runtime/tuning.hpp"

namespace tuv {

// The register tile of a work-item: `rows` rows x panel() columns, the columns as `vectors`
// vectors of `vector` floats; `groups` row groups per work-group of the multiply share one
// column panel in cache. The kernels take them as -D options (buildOptions). Each device runs
// with its own (GemmTile::of): its tuning database's ("gemm", `tuv bench --tune`), else the
// shape gemmTuning picks for what the device is. Every shape sums each output in the same order,
// so all of them give the same bits.
struct GemmTile {
  int rows = 8, vectors = 3, vector = 16, groups = 16;
  int panel() const { return vectors * vector; }
  int64_t rowGroups(int64_t r) const { return (r + rows - 1) / rows; }
  int64_t panels(int64_t cols) const { return (cols + panel() - 1) / panel(); }
  // Floats in a packed B (depth x cols), padded to whole panels; work-groups of a multiply.
  size_t packedPanels(int64_t depth, int64_t cols) const { return static_cast<size_t>(panels(cols) * depth * panel()); }
  int64_t workGroups(int64_t r, int64_t cols) const { return panels(cols) * ((rowGroups(r) + groups - 1) / groups); }
  std::string buildOptions() const;
  static GemmTile of(const DeviceInfo& device);
};
// The family's parameters (TILE_ROWS, TILE_VECTORS, VECTOR, GROUPS) with `device`'s defaults.
TunableFamily gemmTuning(const DeviceInfo& device);

// A matrix on a device buffer: (i, j) is element
//   offset + (i / rowGroup)*rowGroupStride + (i % rowGroup)*row + (j / group)*groupStride + (j % group)*col.
// Row-major, transposed, and the channel x pixel matrices of NCHW tensors whose columns (or
// rows) run over several images are all views.
struct MatrixView {
  static constexpr int64_t kWhole = std::numeric_limits<int64_t>::max() / 2;  // a "group" that never splits
  const cl::Buffer* buffer = nullptr;
  int64_t offset = 0;
  int64_t row = 0, rowGroup = kWhole, rowGroupStride = 0;
  int64_t col = 1, group = kWhole, groupStride = 0;

  static MatrixView rowMajor(const cl::Buffer& buffer, int64_t cols, int64_t offset = 0);
  // The transpose of a row-major rows x cols matrix: (i, j) = element j*cols + i.
  static MatrixView transposeOf(const cl::Buffer& buffer, int64_t cols, int64_t offset = 0);
  // An NCHW tensor of `channels` x `pixels` per image as channels x (images * pixels), from
  // image `first` on; pixelsByChannels is its transpose.
  static MatrixView channelsByPixels(const cl::Buffer& buffer, int64_t channels, int64_t pixels, int64_t first = 0);
  static MatrixView pixelsByChannels(const cl::Buffer& buffer, int64_t channels, int64_t pixels, int64_t first = 0);
  int64_t index(int64_t i, int64_t j) const {
    return offset + (i / rowGroup) * rowGroupStride + (i % rowGroup) * row + (j / group) * groupStride +
           (j % group) * col;
  }
};

class PackedGemm {
 public:
  explicit PackedGemm(TensorPool& pool);
  const GemmTile& tile() const { return tile_; }
  // Floats in a packed A (rows x depth) and a packed B (depth x cols): padded to whole tiles.
  size_t packedRows(int64_t rows, int64_t depth) const;
  size_t packedPanels(int64_t depth, int64_t cols) const;
  // Packs rows x depth of `a` into `packed` (at least packedRows floats).
  void packRows(const MatrixView& a, int64_t rows, int64_t depth, Tensor& packed);
  // Packs depth x cols of `b` into `packed` (at least packedPanels floats).
  void packPanels(const MatrixView& b, int64_t depth, int64_t cols, Tensor& packed);
  // C(i, j) = sum_k A(i, k) B(k, j) [+ bias[i]] [+ C(i, j) when accumulate], i < rows, j < cols.
  void multiply(int64_t rows, int64_t cols, int64_t depth, const Tensor& packedA, const Tensor& packedB,
                const MatrixView& c, const Tensor* bias, bool accumulate);
  // Runs a kernel whose arguments are set over the multiply's grid (column panels x row groups,
  // row groups sharing a panel per work-group) x `slices` of the depth: for kernels of the same
  // tile elsewhere (the implicit convolutions, kernels/nn_conv.cl).
  void launchMultiply(cl::Kernel& kernel, int64_t rows, int64_t cols, int slices = 1);
  // Work-groups of a multiply of rows x cols: what `slices` is chosen against.
  int64_t workGroups(int64_t rows, int64_t cols) const;
  // dst (rows x cols, row-major) = the sum of `slices` views src + s * sliceStride in order, or
  // += it when accumulate: transposes, regroupings, slices.
  void copy(const MatrixView& src, int64_t rows, int64_t cols, Tensor& dst, bool accumulate, int slices = 1,
            int64_t sliceStride = 0);

 private:
  void pack(cl::Kernel& kernel, const MatrixView& view, int64_t depth, int64_t extent, int64_t tiles, Tensor& packed);
  // Sets the multiply's arguments; returns the next index.
  cl_uint setMultiplyArgs(cl::Kernel& kernel, int64_t rows, int64_t cols, int64_t depth, const Tensor& a,
                          const Tensor& packedB, const MatrixView& c, const Tensor* bias, bool accumulate);
  TensorPool& pool_;
  GemmTile tile_;
  cl::Kernel packRows_, packPanels_, multiply_, copy_;
};

// Sets a view's seven kernel arguments from `index` on (nn_gemm.cl's VIEW); returns the next.
cl_uint setViewArgs(cl::Kernel& kernel, cl_uint index, const MatrixView& view);

}  // namespace tuv
