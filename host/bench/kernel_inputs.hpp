#pragma once
// Inputs for the kernel tests and benchmarks (tests/, benchmarks/): random UV maps and images
// for the correctness tests, and the benchmarks' frame-sized block map and patterned atlas.
#include <random>

#include <opencv2/core.hpp>

#include "host/core/uvmap.hpp"

namespace tuv::bench {

// A random UV map: each pixel valid with probability `fill`, part uniform in 1..parts, U, V
// uniform in [0,1] (quantised to multiples of `step` when step > 0).
UvMap randomUvMap(int width, int height, int parts, double fill, std::mt19937& rng, float step = 0);
cv::Mat randomImage(cv::Size size, std::mt19937& rng);  // CV_32FC4 in [0,1], alpha 1

// A frame-sized UV map in the DensePose atlas: the frame cut into 4 x 6 blocks with one part
// each and smooth UVs inside, every pixel foreground (the heaviest case).
UvMap blockUvMap(int width, int height);
// The synthetic sequences' patterned atlas (DensePose layout, `tile` texels a side).
cv::Mat patternedAtlas(int tile);

}  // namespace tuv::bench
