// libFuzzer harness: the JSON run config reader (loadRunConfig, then RunConfig::validate, as
// `tuv run --config` reads one).
#include "host/pipeline/run_config.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const tuv::fs::path file = tuv::fuzz::writeInput(data, size, "run.json");
  return tuv::fuzz::readRefusingBadFiles([&] {
    tuv::RunConfig config;
    tuv::loadRunConfig(file, config);
    config.validate();
  });
}
