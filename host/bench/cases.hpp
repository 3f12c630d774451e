#pragma once
// The catalogue of `tuv bench`: every kernel family, at 256x256, 720x940 and 1920x1080 (the
// network layers at the training shapes of the two presets), each with the baseline it is
// measured against in the same run.
#include <vector>

#include "host/bench/suite.hpp"

namespace tuv::bench {

// `quick`: the cases that take seconds a call (the paper preset's generator step, clBLAST's
// paper layer) are left out, and the self-timing baselines time fewer calls.
std::vector<BenchCase> benchCases(bool quick);

}  // namespace tuv::bench
