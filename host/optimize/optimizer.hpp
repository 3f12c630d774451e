#pragma once
// UV optimization on an OpenCL device (kernels/uvopt.cl): the objective of objective.hpp
// minimised by gradient descent (the paper's) or Adam, with parts fixed and every position kept
// inside its tile. One UvOptimizer per device and worker; buffers are reused between frames.
#include <string>
#include <vector>

#include "host/optimize/objective.hpp"
#include "host/optimize/optimize_params.hpp"
#include "host/runtime/opencl.hpp"
#include "host/runtime/tuning.hpp"

namespace tuv {

struct LossRecord {
  int step;
  ObjectiveValue value;
};

// The family's tunable build constants (host/runtime/tuning.hpp): LOCAL, BIN, BIN_RUN, BIN_LOCAL.
const TunableFamily& uvoptTuning();

class UvOptimizer {
 public:
  explicit UvOptimizer(Device& device);

  // Optimises the UVs of one frame (image: CV_32FC4); returns the new map, and the loss curve.
  UvMap optimize(const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas, const OptimizeParams& params,
                 std::vector<LossRecord>* curve = nullptr);

  // For the tests: the objective and its gradient (CV_32FC2) at texel positions (CV_64FC2).
  ObjectiveValue evaluate(const UvProblem& problem, const cv::Mat& positions, const ObjectiveWeights& weights,
                          cv::Mat* gradient);

  // Device-resident steps, for the benchmarks: load a problem once, then time the steps alone.
  void load(const UvProblem& problem, const cv::Mat& positions, const ObjectiveWeights& weights);
  void enqueueStep(const OptimizeParams& params, int t);  // step t (from 1): the gradient passes and the update
  // The same step, each pass's event beside its kernel's name (the queue profiles): what
  // tuv bench's per-pass rows time. The kernels of an Adam step, in order:
  std::vector<std::pair<std::string, cl::Event>> enqueueStepPasses(const OptimizeParams& params, int t);
  static const std::vector<std::string>& adamStepKernels();

 private:
  // optimize() on the foreground's bounding box.
  UvMap optimizeBox(const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas, const OptimizeParams& params,
                    std::vector<LossRecord>* curve);
  // `steps` steps from `positions` (CV_64FC2) on one image; returns the new positions.
  cv::Mat run(const UvProblem& problem, const cv::Mat& positions, const OptimizeParams& params,
              std::vector<LossRecord>* curve);
  void allocateBins(int parts, size_t pixels);  // load()'s
  void normaliseWeights(const cv::Mat& part, const ObjectiveWeights& weights);
  void computeGradient();
  ObjectiveValue loss();
  void step(const OptimizeParams& params, int t);
  cv::Mat downloadPositions();
  // launch(), the event kept beside the kernel's name while passes_ is set.
  void run(cl::Kernel& kernel, size_t global, size_t local);

  std::vector<std::pair<std::string, cl::Event>>* passes_ = nullptr;

  Device& device_;
  size_t local_, binLocal_;  // uvoptTuning()'s values on this device
  int bin_, binRun_;
  cl::Kernel binCount_, binScan_, binScatter_, texture_, adjoint_, termBitsKernel_, gradient_, smoothnessKernel_,
      descend_, adam_, loss_;
  cl::Buffer part_, pos_, image_, offsets_, tex_, adj_, grad_, m_, v_, partial_;
  cl::Buffer termBits_;   // the smoothness terms each pixel takes part in (uvopt_terms)
  cl::Buffer posPadded_;  // pos_ with margins of margin_ positions (uvopt_smoothness)
  int margin_ = 0;
  // The pixels sorted into bins of texels (see uvopt.cl): per bin its count and first place,
  // per pixel its (up to four) bins and places in them, and the sorted pixel indices.
  cl::Buffer binCounts_, binStart_, memberBin_, memberSlot_, binPixels_;
  int width_ = 0, height_ = 0, tile_ = 0, texWidth_ = 0, texels_ = 0, binsPerSide_ = 0, bins_ = 0;
  float cImage_ = 0;
  struct Smoothness {  // the kernels' Smoothness struct: k1x, k1y, k2x, k2y, k2xy
    cl_float k[5] = {0, 0, 0, 0, 0};
  } smoothness_;
};

}  // namespace tuv
