#pragma once
// The warp kernel family's descriptor (kernels/warp.cl, host/warp), after CLBlast's
// test/routines: for each variant (gather or splat, in each Sampling mode) how its inputs are
// made, the device run, the C++ reference and how close the two must be, and the bytes and
// flops one call moves. The tests (tests/warp/test_warp.cpp) and `tuv bench`
// (host/bench/cases.cpp) both go through it.
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "host/warp/warp.hpp"

namespace tuv::bench {

struct WarpInputs {
  AtlasLayout atlas;
  UvMap uv;
  cv::Mat image;    // CV_32FC4 frame: what splat reads
  cv::Mat texture;  // CV_32FC4 atlas: what gather reads
};

// How the tests' random inputs are drawn.
struct RandomWarpSpec {
  cv::Size frame;
  AtlasLayout atlas;
  int parts = 24;
  double fill = 1;   // the fraction of pixels with a UV
  float uvStep = 0;  // quantise U and V to this step (0: no)
  int holes = 0;     // texels of the texture (gather) made holes, so coverage-aware paths run
};

enum class WarpDirection { Gather, Splat };

struct WarpRoutine {
  WarpDirection direction = WarpDirection::Gather;
  Sampling sampling = Sampling::Bilinear;
  Background background;  // gather's

  // The family: both directions in every sampling mode.
  static std::vector<WarpRoutine> all();
  std::string name() const;  // "gather", "splat/nearest", ...

  // Inputs. Random: the UV map, then the input this direction reads (the texture, with its
  // holes, or the frame), drawn from rng in that order. Benchmark: the block UV map over a
  // patterned 200-texel atlas, and the frame gathered from it.
  WarpInputs randomInputs(const RandomWarpSpec& spec, std::mt19937& rng) const;
  static WarpInputs benchmarkInputs(cv::Size frame);

  // The device run, whole (upload, kernels, download) ...
  cv::Mat run(WarpKernels& warp, const WarpInputs& in) const;
  // ... or split, for the benchmarks to time the kernels on device-resident buffers.
  void upload(WarpKernels& warp, const WarpInputs& in) const;
  cl::Event enqueue(WarpKernels& warp, const WarpInputs& in) const;

  // The C++ reference, and the largest difference from it a device result may have.
  cv::Mat reference(const WarpInputs& in) const;
  double tolerance() const;

  // Work of one call: bytes read and written, and floating-point operations.
  double bytes(const WarpInputs& in) const;
  double flops(const WarpInputs& in) const;
};

}  // namespace tuv::bench
