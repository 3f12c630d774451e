// libFuzzer harness: the network checkpoint (safetensors) reader (readCheckpoint).
#include <cstdlib>

#include "host/nn/checkpoint.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const tuv::fs::path file = tuv::fuzz::writeInput(data, size, "model.safetensors");
  return tuv::fuzz::readRefusingBadFiles([&] {
    const tuv::Checkpoint c = tuv::readCheckpoint(file);
    // Every tensor read holds exactly its shape's values.
    for (const auto& [name, t] : c.tensors)
      if (t.data.size() != t.count()) std::abort();
  });
}
