#include "host/optimize/optimizer.hpp"

#include <cmath>

#include <algorithm>

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/warp/warp.hpp"

namespace tuv {

namespace {
// uvopt.cl includes warp.cl, so it takes warp.cl's options too.
std::string uvoptBuildOptions(const TunedValues& t) {
  return warpBuildOptions() + " " +
         buildOptions({{"BIN", t.at("BIN")}, {"BIN_RUN", t.at("BIN_RUN")}, {"LOSS_GROUP", t.at("LOCAL")}});
}
}  // namespace

const TunableFamily& uvoptTuning() {
  // Shared with kernels/uvopt.cl as build options (LOSS_GROUP is LOCAL: the loss reduction's
  // group). BIN_LOCAL 1: one bin a work-group (4 or 16 measured no faster untuned; a bin's cost
  // varies with its pixels).
  static const TunableFamily family{"uvopt",
                                    {{"LOCAL", 64, {16, 32, 64, 128, 256}},  // the pixel kernels' work-group size
                                     {"BIN", 16, {8, 16, 32}},               // texels per side of a bin
                                     {"BIN_RUN", 16, {4, 8, 16, 32}},        // pixels per work-item of uvopt_bin_count
                                     {"BIN_LOCAL", 1, {1, 2, 4, 8}}}};       // bins per work-group
  return family;
}

UvOptimizer::UvOptimizer(Device& device) : device_(device) {
  const TunedValues tuning = tunedValues(device.info(), uvoptTuning());
  local_ = tuning.at("LOCAL");
  binLocal_ = tuning.at("BIN_LOCAL");
  bin_ = static_cast<int>(tuning.at("BIN"));
  binRun_ = static_cast<int>(tuning.at("BIN_RUN"));
  const std::pair<cl::Kernel*, const char*> kernels[] = {{&binCount_, "uvopt_bin_count"},
                                                         {&binScan_, "uvopt_bin_scan"},
                                                         {&binScatter_, "uvopt_bin_scatter"},
                                                         {&texture_, "uvopt_bin_texture"},
                                                         {&adjoint_, "uvopt_bin_adjoint"},
                                                         {&termBitsKernel_, "uvopt_terms"},
                                                         {&gradient_, "uvopt_gradient"},
                                                         {&smoothnessKernel_, "uvopt_smoothness"},
                                                         {&descend_, "uvopt_descend"},
                                                         {&adam_, "uvopt_adam"},
                                                         {&loss_, "uvopt_loss"}};
  const std::string options = uvoptBuildOptions(tuning);
  for (const auto& [kernel, name] : kernels) *kernel = device.kernel("uvopt.cl", name, options);
}

void UvOptimizer::load(const UvProblem& problem, const cv::Mat& positions, const ObjectiveWeights& weights) {
  const cv::Mat& part = problem.part;
  CV_Assert(part.type() == CV_8UC1 && part.isContinuous() && problem.image.type() == CV_32FC4 &&
            problem.image.size() == part.size() && positions.size() == part.size());
  auto& ctx = device_.context();
  width_ = part.cols;
  height_ = part.rows;
  tile_ = problem.atlas.tile;
  texWidth_ = problem.atlas.width();
  texels_ = problem.atlas.size().area();
  const size_t n = part.total();
  cv::Mat pos32;
  positions.convertTo(pos32, CV_32FC2);
  std::vector<int32_t> offsets = problem.atlas.tileOffsetTable();
  cv::Mat image = problem.image.isContinuous() ? problem.image : problem.image.clone();
  auto& q = device_.queue();
  // The per-pixel buffers are padded to whole work-groups with background pixels, so that the
  // pixel kernels need no bounds tests. The positions also have margins for the smoothness
  // passes (see uvopt_smoothness); the other kernels see the frame alone, through a sub-buffer
  // (whose start the device must align).
  const size_t groups = roundUp(n, local_);
  auto padded = [&](cl_mem_flags flags, size_t bytesPerPixel, const void* data) {
    cl::Buffer b(ctx, flags, groups * bytesPerPixel);
    q.enqueueFillBuffer(b, cl_uchar(0), 0, groups * bytesPerPixel);
    if (data) q.enqueueWriteBuffer(b, CL_TRUE, 0, n * bytesPerPixel, data);
    return b;
  };
  part_ = padded(CL_MEM_READ_ONLY, 1, part.data);
  image_ = padded(CL_MEM_READ_ONLY, 16, image.data);
  grad_ = padded(CL_MEM_READ_WRITE, 8, nullptr);
  m_ = padded(CL_MEM_READ_WRITE, 8, nullptr);
  v_ = padded(CL_MEM_READ_WRITE, 8, nullptr);
  termBits_ = padded(CL_MEM_READ_WRITE, 2, nullptr);
  const size_t align = std::max<size_t>(1, device_.device().getInfo<CL_DEVICE_MEM_BASE_ADDR_ALIGN>() / 64);
  margin_ = static_cast<int>(roundUp(2 * static_cast<size_t>(width_) + 2, align));
  posPadded_ = cl::Buffer(ctx, CL_MEM_READ_WRITE, (2 * margin_ + groups) * 8);
  q.enqueueFillBuffer(posPadded_, cl_float(0), 0, (2 * margin_ + groups) * 8);
  const cl_buffer_region frame{static_cast<size_t>(margin_) * 8, groups * 8};
  pos_ = posPadded_.createSubBuffer(CL_MEM_READ_WRITE, CL_BUFFER_CREATE_TYPE_REGION, &frame);
  q.enqueueWriteBuffer(pos_, CL_TRUE, 0, n * 8, pos32.data);
  offsets_ = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, offsets.size() * 4, offsets.data());
  allocateBins(problem.atlas.parts(), n);
  partial_ = cl::Buffer(ctx, CL_MEM_READ_WRITE, groups / local_ * 16);
  setArgs(termBitsKernel_, part_, width_, height_, termBits_);
  launch(q, termBitsKernel_, groups, local_);
  normaliseWeights(part, weights);
}

// The terms' normalisations, as in the reference.
void UvOptimizer::normaliseWeights(const cv::Mat& part, const ObjectiveWeights& weights) {
  const SmoothnessCounts c = countSmoothnessTerms(part);
  cImage_ = c.foreground ? static_cast<float>(weights.image * 255.0 * 255.0 / (3.0 * c.foreground)) : 0.0f;
  auto per = [](double w, size_t count) { return count ? static_cast<cl_float>(w / count) : 0.0f; };
  smoothness_.k[0] = per(weights.alpha1, c.pairs[0]);
  smoothness_.k[1] = per(weights.alpha1, c.pairs[1]);
  smoothness_.k[2] = per(weights.alpha2, c.triples[0]);
  smoothness_.k[3] = per(weights.alpha2, c.triples[1]);
  smoothness_.k[4] = per(2 * weights.alpha2, c.quads);
}

// The texture, its adjoint and the bins of the atlas' texels: each pixel's footprint is a member
// of up to four bins.
void UvOptimizer::allocateBins(int parts, size_t pixels) {
  auto& ctx = device_.context();
  tex_ = cl::Buffer(ctx, CL_MEM_READ_WRITE, static_cast<size_t>(texels_) * 16);
  adj_ = cl::Buffer(ctx, CL_MEM_READ_WRITE, static_cast<size_t>(texels_) * 16);
  binsPerSide_ = (tile_ + bin_ - 1) / bin_;
  bins_ = parts * binsPerSide_ * binsPerSide_;
  binCounts_ = cl::Buffer(ctx, CL_MEM_READ_WRITE, static_cast<size_t>(bins_) * 4);
  device_.queue().enqueueFillBuffer(binCounts_, cl_uint(0), 0,
                                    static_cast<size_t>(bins_) * 4);  // then kept zero by the scan
  binStart_ = cl::Buffer(ctx, CL_MEM_READ_WRITE, static_cast<size_t>(bins_ + 1) * 4);
  memberBin_ = cl::Buffer(ctx, CL_MEM_READ_WRITE, pixels * 16);
  memberSlot_ = cl::Buffer(ctx, CL_MEM_READ_WRITE, pixels * 16);
  binPixels_ = cl::Buffer(ctx, CL_MEM_READ_WRITE, pixels * 16);  // up to four bins a pixel
}

void UvOptimizer::computeGradient() {
  const int pixels = width_ * height_;
  setArgs(binCount_, part_, pos_, pixels, tile_, binsPerSide_, binCounts_, memberBin_, memberSlot_);
  run(binCount_, (pixels + binRun_ - 1) / binRun_, local_);
  setArgs(binScan_, binCounts_, bins_, binStart_);
  run(binScan_, 1, 1);
  setArgs(binScatter_, memberBin_, memberSlot_, binStart_, pixels, binPixels_);
  run(binScatter_, pixels, local_);
  setArgs(texture_, pos_, image_, binStart_, binPixels_, offsets_, bins_, binsPerSide_, tile_, texWidth_, tex_);
  run(texture_, bins_, binLocal_);
  setArgs(adjoint_, pos_, image_, tex_, binStart_, binPixels_, offsets_, bins_, binsPerSide_, tile_, texWidth_, adj_);
  run(adjoint_, bins_, binLocal_);
  setArgs(gradient_, part_, pos_, image_, tex_, adj_, offsets_, pixels, tile_, texWidth_, cImage_, grad_);
  run(gradient_, pixels, local_);
  setArgs(smoothnessKernel_, termBits_, posPadded_, margin_, width_, smoothness_, grad_);
  run(smoothnessKernel_, pixels, local_);
}

ObjectiveValue UvOptimizer::loss() {
  // Uses the texture of the last computeGradient().
  auto& q = device_.queue();
  const int pixels = width_ * height_;
  setArgs(loss_, part_, termBits_, posPadded_, margin_, pos_, image_, tex_, offsets_, pixels, width_, tile_, texWidth_,
          cImage_, smoothness_, partial_);
  launch(q, loss_, pixels, local_);
  const size_t groups = roundUp(pixels, local_) / local_;
  std::vector<cl_float4> partial(groups);
  q.enqueueReadBuffer(partial_, CL_TRUE, 0, groups * 16, partial.data());
  ObjectiveValue v;
  for (const auto& p : partial) {
    v.image += p.s[0];
    v.first += p.s[1];
    v.second += p.s[2];
  }
  return v;
}

void UvOptimizer::step(const OptimizeParams& params, int t) {
  const size_t coordinates = 2 * roundUp(static_cast<size_t>(width_) * height_, local_);
  const float last = static_cast<float>(tile_ - 1), rate = static_cast<float>(params.rate);
  if (params.method == OptimizeParams::Method::GradientDescent) {
    setArgs(descend_, part_, grad_, rate, last, pos_);
    run(descend_, coordinates, local_);
    return;
  }
  const double b1 = OptimizeParams::kAdamBeta1, b2 = OptimizeParams::kAdamBeta2;
  setArgs(adam_, part_, grad_, rate, static_cast<float>(b1), static_cast<float>(b2),
          static_cast<float>(1 - std::pow(b1, t)), static_cast<float>(1 - std::pow(b2, t)),
          static_cast<float>(OptimizeParams::kAdamEpsilon), last, m_, v_, pos_);
  run(adam_, coordinates, local_);
}

void UvOptimizer::enqueueStep(const OptimizeParams& params, int t) {
  computeGradient();
  step(params, t);
}

void UvOptimizer::run(cl::Kernel& kernel, size_t global, size_t local) {
  cl::Event e = launch(device_.queue(), kernel, global, local);
  if (passes_) passes_->emplace_back(kernel.getInfo<CL_KERNEL_FUNCTION_NAME>().c_str(), e);
}

std::vector<std::pair<std::string, cl::Event>> UvOptimizer::enqueueStepPasses(const OptimizeParams& params, int t) {
  std::vector<std::pair<std::string, cl::Event>> passes;
  passes_ = &passes;
  try {
    enqueueStep(params, t);
  } catch (...) {
    passes_ = nullptr;
    throw;
  }
  passes_ = nullptr;
  return passes;
}

const std::vector<std::string>& UvOptimizer::adamStepKernels() {
  static const std::vector<std::string> names{"uvopt_bin_count",   "uvopt_bin_scan",    "uvopt_bin_scatter",
                                              "uvopt_bin_texture", "uvopt_bin_adjoint", "uvopt_gradient",
                                              "uvopt_smoothness",  "uvopt_adam"};
  return names;
}

cv::Mat UvOptimizer::downloadPositions() {
  cv::Mat p32(height_, width_, CV_32FC2);
  device_.queue().enqueueReadBuffer(pos_, CL_TRUE, 0, p32.total() * 8, p32.data);
  cv::Mat p;
  p32.convertTo(p, CV_64FC2);
  return p;
}

ObjectiveValue UvOptimizer::evaluate(const UvProblem& problem, const cv::Mat& positions,
                                     const ObjectiveWeights& weights, cv::Mat* gradient) {
  load(problem, positions, weights);
  computeGradient();
  const ObjectiveValue v = loss();
  if (gradient) {
    gradient->create(height_, width_, CV_32FC2);
    device_.queue().enqueueReadBuffer(grad_, CL_TRUE, 0, gradient->total() * 8, gradient->data);
  }
  return v;
}

cv::Mat UvOptimizer::run(const UvProblem& problem, const cv::Mat& positions, const OptimizeParams& params,
                         std::vector<LossRecord>* curve) {
  load(problem, positions, params.weights);
  double previous = -1;
  int done = 0;
  for (int t = 1; t <= params.steps; ++t) {
    computeGradient();
    if (params.lossEvery > 0 && (t - 1) % params.lossEvery == 0) {
      // The loss at the positions this step starts from.
      const ObjectiveValue v = loss();
      if (curve) curve->push_back({t - 1, v});
      if (params.tolerance > 0 && previous > 0 && previous - v.total() < params.tolerance * previous) break;
      previous = v.total();
    }
    step(params, t);
    done = t;
  }
  if (curve) {
    computeGradient();
    curve->push_back({done, loss()});
  }
  return downloadPositions();
}

namespace {
// One pyramid level down: each 2x2 block becomes one pixel of the block's most common part
// (ties: the lower part), with the block's mean colour and the mean texel position of the
// block's pixels of that part.
struct Level {
  cv::Mat image, part, positions;
};

Level halve(const Level& fine) {
  const int w = (fine.part.cols + 1) / 2, h = (fine.part.rows + 1) / 2;
  Level c{cv::Mat(), cv::Mat(h, w, CV_8UC1, cv::Scalar(0)), cv::Mat(h, w, CV_64FC2, cv::Scalar(0, 0))};
  cv::resize(fine.image, c.image, {w, h}, 0, 0, cv::INTER_AREA);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int votes[kMaxPart + 1] = {0};
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx)
          if (2 * y + dy < fine.part.rows && 2 * x + dx < fine.part.cols)
            ++votes[fine.part.at<uint8_t>(2 * y + dy, 2 * x + dx)];
      const int k = static_cast<int>(std::max_element(votes + 1, votes + kMaxPart + 1) - votes);
      if (votes[k] == 0) continue;
      cv::Vec2d sum(0, 0);
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx)
          if (2 * y + dy < fine.part.rows && 2 * x + dx < fine.part.cols &&
              fine.part.at<uint8_t>(2 * y + dy, 2 * x + dx) == k)
            sum += fine.positions.at<cv::Vec2d>(2 * y + dy, 2 * x + dx);
      c.part.at<uint8_t>(y, x) = static_cast<uint8_t>(k);
      c.positions.at<cv::Vec2d>(y, x) = sum / static_cast<double>(votes[k]);
    }
  return c;
}
}  // namespace

UvMap UvOptimizer::optimize(const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas,
                            const OptimizeParams& params, std::vector<LossRecord>* curve) {
  // Background pixels take part in no term, so only the foreground's bounding box is optimised:
  // the pixel passes then skip the rest of the frame (the UVs come out the same; the recorded
  // losses may differ in their last bits, summed in other groups). With coarse levels the whole
  // frame is kept: the pyramid's levels and blocks depend on the frame's size.
  cv::Rect box = params.levels > 1 ? cv::Rect() : cv::boundingRect(uv.part);
  if (box.empty()) box = cv::Rect(0, 0, uv.width(), uv.height());
  UvMap inBox;
  inBox.part = uv.part(box).clone();
  inBox.uv = uv.uv(box).clone();
  const UvMap optimized = optimizeBox(image(box).clone(), inBox, atlas, params, curve);
  UvMap result(uv.width(), uv.height());
  uv.part.copyTo(result.part);
  optimized.uv.copyTo(result.uv(box));
  return result;
}

UvMap UvOptimizer::optimizeBox(const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas,
                               const OptimizeParams& params, std::vector<LossRecord>* curve) {
  std::vector<Level> pyramid{{image, uv.part, pixelTilePositions(uv, atlas.tile)}};
  while (static_cast<int>(pyramid.size()) < params.levels && pyramid.back().part.cols >= 64 &&
         pyramid.back().part.rows >= 64)
    pyramid.push_back(halve(pyramid.back()));
  // Coarsest first; each level's moves are carried to the pixels of the same part below it.
  const double last = atlas.tile - 1;
  for (size_t l = pyramid.size() - 1; l > 0; --l) {
    const Level& c = pyramid[l];
    const cv::Mat moved = run({atlas, c.image, c.part}, c.positions, params, nullptr) - c.positions;
    Level& f = pyramid[l - 1];
    for (int y = 0; y < f.part.rows; ++y)
      for (int x = 0; x < f.part.cols; ++x) {
        const int k = f.part.at<uint8_t>(y, x);
        if (!k || c.part.at<uint8_t>(y / 2, x / 2) != k) continue;
        cv::Vec2d& p = f.positions.at<cv::Vec2d>(y, x);
        p += moved.at<cv::Vec2d>(y / 2, x / 2);
        p = cv::Vec2d(std::clamp(p[0], 0.0, last), std::clamp(p[1], 0.0, last));
      }
  }
  const cv::Mat result = run({atlas, image, uv.part}, pyramid[0].positions, params, curve);
  return fromPixelTilePositions(result, uv.part, atlas.tile);
}

}  // namespace tuv
