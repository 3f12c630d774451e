#include "host/warp/warp.hpp"

#include <cstdlib>

#include "host/core/errors.hpp"

namespace tuv {

void checkParts(const UvMap& uv, const AtlasLayout& atlas) {
  if (uv.maxPart() > atlas.parts())
    throw Error("UV map has part " + std::to_string(uv.maxPart()) + " but the atlas has only " +
                std::to_string(atlas.parts()) + " tiles");
}

namespace {
constexpr size_t kGatherRun = 8;  // pixels per work-item in gather

cl_float4 toFloat4(const cv::Scalar& s) {
  cl_float4 v;
  for (int i = 0; i < 4; ++i) v.s[i] = static_cast<float>(s[i]);
  return v;
}

// The test hook TUV_TEST_SLOW_GATHER=N: gather makes its lookups N times (default 1).
long gatherRepeat() {
  const char* n = std::getenv("TUV_TEST_SLOW_GATHER");
  return n && std::atol(n) > 1 ? std::min(std::atol(n), 1000L) : 1;
}
}  // namespace

const TunableFamily& warpTuning() {
  // A fixed size per kernel (PoCL compiles once per local size); 256 measured best untuned.
  static const TunableFamily family{
      "warp", {{"GATHER_LOCAL", 256, {32, 64, 128, 256, 512}}, {"SPLAT_LOCAL", 256, {32, 64, 128, 256, 512}}}};
  return family;
}

std::string warpBuildOptions() {
  return buildOptions({{"GATHER_RUN", kGatherRun},
                       {"GATHER_REPEAT", gatherRepeat()},
                       {"SAMPLE_BILINEAR", static_cast<int>(Sampling::Bilinear)},
                       {"SAMPLE_NEAREST", static_cast<int>(Sampling::Nearest)},
                       {"SAMPLE_TRUNCATE", static_cast<int>(Sampling::Truncate)}});
}

WarpKernels::WarpKernels(Device& device) : WarpKernels(device, tunedValues(device.info(), warpTuning())) {}

WarpKernels::WarpKernels(Device& device, const TunedValues& tuning)
    : device_(device),
      gatherLocal_(tuning.at("GATHER_LOCAL")),
      splatLocal_(tuning.at("SPLAT_LOCAL")),
      gather_(device.kernel("warp.cl", "gather", warpBuildOptions())),
      splatAcc_(device.kernel("warp.cl", "splat_accumulate", warpBuildOptions())),
      splatResolve_(device.kernel("warp.cl", "splat_resolve", warpBuildOptions())),
      lastAcc_(device.kernel("warp.cl", "splat_last_accumulate", warpBuildOptions())),
      lastResolve_(device.kernel("warp.cl", "splat_last_resolve", warpBuildOptions())) {}

void WarpKernels::ensure(cl::Buffer& buffer, size_t& capacity, size_t bytes) {
  bytes = std::max<size_t>(bytes, 16);
  if (bytes <= capacity) return;
  buffer = cl::Buffer(device_.context(), CL_MEM_READ_WRITE, bytes);
  capacity = bytes;
}

cl::Buffer& WarpKernels::tileOffsets(const AtlasLayout& atlas) {
  if (offsetsFor_.tile == atlas.tile && offsetsFor_.tileRows == atlas.tileRows &&
      offsetsFor_.tileCols == atlas.tileCols && offsetsBytes_ > 0)
    return offsets_;
  const std::vector<int32_t> table = atlas.tileOffsetTable();
  ensure(offsets_, offsetsBytes_, table.size() * sizeof(cl_int));
  device_.queue().enqueueWriteBuffer(offsets_, CL_TRUE, 0, table.size() * sizeof(cl_int), table.data());
  offsetsFor_ = atlas;
  return offsets_;
}

void WarpKernels::uploadUv(const UvMap& uv) {
  CV_Assert(uv.part.isContinuous() && uv.uv.isContinuous());
  const size_t n = uv.part.total();
  ensure(part_, partBytes_, n);
  ensure(uv_, uvBytes_, n * sizeof(cl_float2));
  device_.queue().enqueueWriteBuffer(part_, CL_FALSE, 0, n, uv.part.data);
  device_.queue().enqueueWriteBuffer(uv_, CL_FALSE, 0, n * sizeof(cl_float2), uv.uv.data);
  imageSize_ = uv.size();
  // The writes read host memory the caller owns: finish before returning.
  device_.queue().finish();
}

void WarpKernels::uploadImage(const cv::Mat& image) {
  CV_Assert(image.type() == CV_32FC4 && image.isContinuous());
  ensure(image_, imageBytes_, image.total() * 16);
  device_.queue().enqueueWriteBuffer(image_, CL_TRUE, 0, image.total() * 16, image.data);
}

void WarpKernels::uploadTexture(const cv::Mat& texture) {
  CV_Assert(texture.type() == CV_32FC4 && texture.isContinuous());
  ensure(texture_, textureBytes_, texture.total() * 16);
  device_.queue().enqueueWriteBuffer(texture_, CL_TRUE, 0, texture.total() * 16, texture.data);
}

cl::Event WarpKernels::enqueueGather(const AtlasLayout& atlas, Sampling s, const Background& bg) {
  const int pixels = imageSize_.area();
  ensure(output_, outputBytes_, static_cast<size_t>(pixels) * 16);
  // The background image argument is unused (any buffer will do) when the background is a colour.
  setArgs(gather_, part_, uv_, texture_, tileOffsets(atlas), bg.image ? image_ : output_, bg.image ? 1 : 0,
          toFloat4(bg.color), pixels, atlas.tile, atlas.width(), static_cast<int>(s), output_);
  return launch(device_.queue(), gather_, (pixels + kGatherRun - 1) / kGatherRun, gatherLocal_);
}

cl::Event WarpKernels::enqueueSplat(const AtlasLayout& atlas, Sampling s, cl::Event* accumulate) {
  const int pixels = imageSize_.area();
  const int texels = atlas.size().area();
  ensure(texture_, textureBytes_, static_cast<size_t>(texels) * 16);
  auto& q = device_.queue();
  if (s == Sampling::Truncate) {
    ensure(scratch_, scratchBytes_, static_cast<size_t>(texels) * sizeof(cl_int));
    accumulatorsClear_ = false;
    q.enqueueFillBuffer(scratch_, cl_int(0), 0, static_cast<size_t>(texels) * sizeof(cl_int));
    setArgs(lastAcc_, part_, uv_, tileOffsets(atlas), pixels, atlas.tile, atlas.width(), scratch_);
    const cl::Event acc = launch(q, lastAcc_, pixels, splatLocal_);
    if (accumulate) *accumulate = acc;
    setArgs(lastResolve_, scratch_, image_, texels, texture_);
    return launch(q, lastResolve_, texels, splatLocal_);
  }
  // The accumulators start at zero and splat_resolve leaves them at zero: clear only when the
  // buffer is new (or was last used for --compat).
  const size_t accBytes = static_cast<size_t>(texels) * 8 * sizeof(cl_uint);
  const size_t before = scratchBytes_;
  ensure(scratch_, scratchBytes_, accBytes);
  if (scratchBytes_ != before || !accumulatorsClear_) q.enqueueFillBuffer(scratch_, cl_uint(0), 0, scratchBytes_);
  accumulatorsClear_ = true;
  setArgs(splatAcc_, part_, uv_, image_, tileOffsets(atlas), pixels, atlas.tile, atlas.width(), static_cast<int>(s),
          scratch_);
  const cl::Event acc = launch(q, splatAcc_, pixels, splatLocal_);
  if (accumulate) *accumulate = acc;
  setArgs(splatResolve_, scratch_, texels, kMinSplatWeight, texture_);
  return launch(q, splatResolve_, texels, splatLocal_);
}

cv::Mat WarpKernels::downloadOutput() {
  cv::Mat out(imageSize_, CV_32FC4);
  device_.queue().enqueueReadBuffer(output_, CL_TRUE, 0, out.total() * 16, out.data);
  return out;
}

cv::Mat WarpKernels::downloadTexture(const AtlasLayout& atlas) {
  cv::Mat out(atlas.size(), CV_32FC4);
  device_.queue().enqueueReadBuffer(texture_, CL_TRUE, 0, out.total() * 16, out.data);
  return out;
}

cv::Mat WarpKernels::gather(const UvMap& uv, const cv::Mat& texture, const AtlasLayout& atlas, Sampling s,
                            const Background& bg) {
  if (texture.size() != atlas.size() || texture.type() != CV_32FC4)
    throw Error("gather: texture does not match the atlas layout");
  checkParts(uv, atlas);
  uploadUv(uv);
  uploadTexture(texture);
  if (bg.image) {
    CV_Assert(bg.image->size() == uv.size());
    uploadImage(*bg.image);
  }
  enqueueGather(atlas, s, bg);
  return downloadOutput();
}

cv::Mat WarpKernels::splat(const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas, Sampling s) {
  if (image.size() != uv.size()) throw Error("splat: image and UV map differ in size");
  checkParts(uv, atlas);
  uploadUv(uv);
  uploadImage(image);
  enqueueSplat(atlas, s);
  return downloadTexture(atlas);
}

}  // namespace tuv
