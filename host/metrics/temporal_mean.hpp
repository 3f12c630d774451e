#pragma once
// The trivial temporal baseline a generator with context must beat: no training, each
// pixel's raw U, V averaged over the frames t - r .. t + r where its raw part is frame t's part.
// It steadies DensePose's frame-to-frame jitter where the person holds still, and follows the
// part map of frame t exactly (a pixel keeps its part; one no part covers stays empty).
#include <vector>

#include "host/core/uvmap.hpp"

namespace tuv {

// Frame `centre` of `window` (frames t - r .. t + r as the sequence has them, all one size)
// with each covered pixel's U, V the mean over the frames of the window whose part there is the
// same. Error for maps of other sizes or a centre outside the window.
UvMap temporalMean(const std::vector<UvMap>& window, size_t centre);

}  // namespace tuv
