#pragma once
// Device tensors of the network engine: float32, NCHW, contiguous, in buffers taken
// from a per-device pool. A training step allocates the same sizes every time, so the pool keeps
// released buffers by size and hands them out again instead of going back to the driver; a
// tensor returns its buffer when it is destroyed. Host copies only through upload/download.
#include <cstdint>
#include <map>
#include <mutex>
#include <vector>

#include "host/nn/checkpoint.hpp"
#include "host/runtime/opencl.hpp"

namespace tuv {

// Whether a backward pass replaces what a gradient tensor holds or adds to it: several losses
// feeding one prediction, or a layer applied to several batches in one step (a discriminator on
// real and on fake), sum into one gradient.
enum class GradientMode { Overwrite, Accumulate };

class TensorPool {
 public:
  explicit TensorPool(Device& device) : device_(device) {}
  TensorPool(const TensorPool&) = delete;
  TensorPool& operator=(const TensorPool&) = delete;
  Device& device() { return device_; }

  // A buffer of exactly `bytes` (> 0): a released one of that size, else a new one. Error when
  // the size is more than the device can allocate, naming both.
  cl::Buffer acquire(size_t bytes);
  void release(cl::Buffer buffer, size_t bytes);
  size_t bytesInUse() const;   // handed out, not yet released
  size_t bytesCached() const;  // released, kept for reuse

 private:
  Device& device_;
  mutable std::mutex mutex_;
  std::multimap<size_t, cl::Buffer> free_;
  size_t inUse_ = 0, cached_ = 0;
};

class Tensor {
 public:
  Tensor() = default;
  Tensor(TensorPool& pool, std::vector<int64_t> shape);  // contents undefined
  ~Tensor();
  Tensor(Tensor&& other) noexcept;
  Tensor& operator=(Tensor&& other) noexcept;
  Tensor(const Tensor&) = delete;
  Tensor& operator=(const Tensor&) = delete;

  const std::vector<int64_t>& shape() const { return shape_; }
  // Elements to step over for one step along each dimension (row-major: the last is 1).
  std::vector<int64_t> strides() const;
  size_t count() const { return count_; }
  size_t bytes() const { return count_ * sizeof(float); }
  cl::Buffer& buffer() { return buffer_; }
  const cl::Buffer& buffer() const { return buffer_; }
  cl::CommandQueue& queue() const { return pool_->device().queue(); }  // its device's

  void upload(const std::vector<float>& values);  // Error unless count() values
  void fill(float value);                         // every value, on the device
  std::vector<float> download();
  HostTensor toHost() { return {shape_, download()}; }
  static Tensor fromHost(TensorPool& pool, const HostTensor& host);

 private:
  TensorPool* pool_ = nullptr;
  std::vector<int64_t> shape_;
  size_t count_ = 0;
  cl::Buffer buffer_;
};

// Copies `count` items (along the first dimension) of src from item srcFirst into dst from item
// dstFirst, on the device: the frames of a frame-major batch. Error unless the items are alike and
// in range.
void copyItems(const Tensor& src, int64_t srcFirst, Tensor& dst, int64_t dstFirst, int64_t count);

}  // namespace tuv
