#include "host/nn/tensor.hpp"

#include <algorithm>
#include <limits>
#include <string>

#include "host/core/errors.hpp"

namespace tuv {

namespace {
// product(shape), or Error when a size is negative or the product overflows.
size_t countOf(const std::vector<int64_t>& shape) {
  size_t n = 1;
  for (int64_t d : shape) {
    if (d < 0) throw Error("tensor: a negative size in its shape");
    if (d > 0 && n > std::numeric_limits<size_t>::max() / sizeof(float) / static_cast<size_t>(d))
      throw Error("tensor: its shape holds more values than memory can");
    n *= static_cast<size_t>(d);
  }
  return n;
}
}  // namespace

cl::Buffer TensorPool::acquire(size_t bytes) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = free_.find(bytes);
    if (it != free_.end()) {
      cl::Buffer b = it->second;
      free_.erase(it);
      cached_ -= bytes;
      inUse_ += bytes;
      return b;
    }
  }
  const uint64_t limit = device_.device().getInfo<CL_DEVICE_MAX_MEM_ALLOC_SIZE>();
  if (bytes > limit)
    throw Error("tensor of " + std::to_string(bytes) + " bytes: more than " + device_.info().name +
                " allocates at once (" + std::to_string(limit) + " bytes)");
  cl::Buffer b(device_.context(), CL_MEM_READ_WRITE, bytes);
  std::lock_guard<std::mutex> lock(mutex_);
  inUse_ += bytes;
  return b;
}

void TensorPool::release(cl::Buffer buffer, size_t bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  free_.emplace(bytes, std::move(buffer));
  inUse_ -= bytes;
  cached_ += bytes;
}

size_t TensorPool::bytesInUse() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return inUse_;
}

size_t TensorPool::bytesCached() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return cached_;
}

Tensor::Tensor(TensorPool& pool, std::vector<int64_t> shape) : pool_(&pool), shape_(std::move(shape)) {
  count_ = countOf(shape_);
  if (count_ > 0) buffer_ = pool.acquire(bytes());
}

Tensor::~Tensor() {
  if (pool_ && count_ > 0) pool_->release(buffer_, bytes());
}

Tensor::Tensor(Tensor&& other) noexcept
    : pool_(other.pool_), shape_(std::move(other.shape_)), count_(other.count_), buffer_(std::move(other.buffer_)) {
  other.pool_ = nullptr;
  other.count_ = 0;
}

Tensor& Tensor::operator=(Tensor&& other) noexcept {
  if (this != &other) {
    if (pool_ && count_ > 0) pool_->release(buffer_, bytes());
    pool_ = other.pool_;
    shape_ = std::move(other.shape_);
    count_ = other.count_;
    buffer_ = std::move(other.buffer_);
    other.pool_ = nullptr;
    other.count_ = 0;
  }
  return *this;
}

std::vector<int64_t> Tensor::strides() const {
  std::vector<int64_t> s(shape_.size(), 1);
  for (size_t i = shape_.size(); i-- > 1;) s[i - 1] = s[i] * shape_[i];
  return s;
}

void Tensor::upload(const std::vector<float>& values) {
  if (values.size() != count_)
    throw Error("tensor: " + std::to_string(values.size()) + " values for " + std::to_string(count_) + " elements");
  if (count_ > 0) pool_->device().queue().enqueueWriteBuffer(buffer_, CL_TRUE, 0, bytes(), values.data());
}

void Tensor::fill(float value) {
  if (count_ > 0) pool_->device().queue().enqueueFillBuffer(buffer_, value, 0, bytes());
}

std::vector<float> Tensor::download() {
  std::vector<float> values(count_);
  if (count_ > 0) pool_->device().queue().enqueueReadBuffer(buffer_, CL_TRUE, 0, bytes(), values.data());
  return values;
}

Tensor Tensor::fromHost(TensorPool& pool, const HostTensor& host) {
  Tensor t(pool, host.shape);
  t.upload(host.data);
  return t;
}

void copyItems(const Tensor& src, int64_t srcFirst, Tensor& dst, int64_t dstFirst, int64_t count) {
  const std::vector<int64_t>& a = src.shape();
  const std::vector<int64_t>& b = dst.shape();
  if (a.empty() || b.empty() || !std::equal(a.begin() + 1, a.end(), b.begin() + 1, b.end()))
    throw Error("tensor: items of another shape to copy");
  if (count < 0 || srcFirst < 0 || dstFirst < 0 || srcFirst + count > a[0] || dstFirst + count > b[0])
    throw Error("tensor: items to copy out of range");
  if (count == 0 || a[0] == 0) return;
  const size_t item = src.bytes() / static_cast<size_t>(a[0]);
  if (item == 0) return;
  // The destination's queue: both tensors live on one device.
  dst.queue().enqueueCopyBuffer(src.buffer(), dst.buffer(), srcFirst * item, dstFirst * item, count * item);
}

}  // namespace tuv
