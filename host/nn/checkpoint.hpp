#pragma once
// Checkpoints of the network engine in the safetensors format, so that Python's
// `safetensors` and a plain numpy reader open them: an 8-byte little-endian header length, a
// JSON header {"name": {"dtype": "F32", "shape": [...], "data_offsets": [begin, end]}, ...,
// "__metadata__": {"key": "text"}}, then the raw little-endian data, tensor after tensor, in
// name order. Only float32 is written or read. Files are written atomically; a truncated,
// inconsistent or foreign file is refused with an InputError naming the file and the problem.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "host/core/files.hpp"

namespace tuv {

struct HostTensor {
  std::vector<int64_t> shape;  // NCHW for images; [] for a scalar
  std::vector<float> data;     // row-major, product(shape) values
  size_t count() const;        // product(shape)
};

struct Checkpoint {
  std::map<std::string, HostTensor> tensors;    // weights, optimizer state, ...
  std::map<std::string, std::string> metadata;  // free text: preset, step, seed, ...
};

// Throws Error when a tensor's data does not match its shape or a name is empty or reserved.
void writeCheckpoint(const fs::path& path, const Checkpoint& checkpoint);
Checkpoint readCheckpoint(const fs::path& path);

// The tensors a model expects, by name and shape: InputError naming `file` and the first tensor
// that is missing, extra or of another shape ("another preset or tile size?").
void checkCheckpointShapes(const fs::path& file, const Checkpoint& checkpoint,
                           const std::map<std::string, std::vector<int64_t>>& expected);

}  // namespace tuv
