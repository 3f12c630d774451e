#include "host/bench/warp_routine.hpp"

#include "host/bench/kernel_inputs.hpp"

namespace tuv::bench {

std::vector<WarpRoutine> WarpRoutine::all() {
  std::vector<WarpRoutine> family;
  for (WarpDirection d : {WarpDirection::Gather, WarpDirection::Splat})
    for (Sampling s : {Sampling::Bilinear, Sampling::Nearest, Sampling::Truncate}) family.push_back({d, s, {}});
  return family;
}

std::string WarpRoutine::name() const {
  const std::string base = direction == WarpDirection::Gather ? "gather" : "splat";
  switch (sampling) {
    case Sampling::Bilinear:
      return base;
    case Sampling::Nearest:
      return base + "/nearest";
    case Sampling::Truncate:
      return base + "/compat";
  }
  return base;
}

WarpInputs WarpRoutine::randomInputs(const RandomWarpSpec& spec, std::mt19937& rng) const {
  WarpInputs in{spec.atlas, randomUvMap(spec.frame.width, spec.frame.height, spec.parts, spec.fill, rng, spec.uvStep),
                cv::Mat(), cv::Mat()};
  if (direction == WarpDirection::Splat) {
    in.image = randomImage(in.uv.size(), rng);
    return in;
  }
  in.texture = randomImage(in.atlas.size(), rng);
  for (int i = 0; i < spec.holes; ++i)
    in.texture.at<cv::Vec4f>(rng() % in.texture.rows, rng() % in.texture.cols)[3] = 0;
  return in;
}

WarpInputs WarpRoutine::benchmarkInputs(cv::Size frame) {
  WarpInputs in{AtlasLayout::densePose(200), blockUvMap(frame.width, frame.height), cv::Mat(), cv::Mat()};
  in.texture = patternedAtlas(in.atlas.tile);
  in.image = gatherReference(in.uv, in.texture, in.atlas, Sampling::Bilinear);
  return in;
}

cv::Mat WarpRoutine::run(WarpKernels& warp, const WarpInputs& in) const {
  return direction == WarpDirection::Gather ? warp.gather(in.uv, in.texture, in.atlas, sampling, background)
                                            : warp.splat(in.image, in.uv, in.atlas, sampling);
}

void WarpRoutine::upload(WarpKernels& warp, const WarpInputs& in) const {
  warp.uploadUv(in.uv);
  if (direction == WarpDirection::Splat) {
    warp.uploadImage(in.image);
    return;
  }
  warp.uploadTexture(in.texture);
  if (background.image) warp.uploadImage(*background.image);
}

cl::Event WarpRoutine::enqueue(WarpKernels& warp, const WarpInputs& in) const {
  return direction == WarpDirection::Gather ? warp.enqueueGather(in.atlas, sampling, background)
                                            : warp.enqueueSplat(in.atlas, sampling);
}

cv::Mat WarpRoutine::reference(const WarpInputs& in) const {
  return direction == WarpDirection::Gather ? gatherReference(in.uv, in.texture, in.atlas, sampling, background)
                                            : splatReference(in.image, in.uv, in.atlas, sampling);
}

double WarpRoutine::tolerance() const {
  // Float sums in another order where weights blend; exact where a texel is copied (gather
  // nearest, and the --compat splat that keeps one pixel).
  if (direction == WarpDirection::Gather) return sampling == Sampling::Bilinear ? 1e-5 : 0.0;
  return sampling == Sampling::Truncate ? 0.0 : 1e-5;
}

double WarpRoutine::bytes(const WarpInputs& in) const {
  const double pixels = in.uv.part.total(), valid = in.uv.validCount(), texels = in.atlas.size().area();
  const double touched = sampling == Sampling::Bilinear ? 4.0 : 1.0;  // texels a valid pixel reaches
  if (direction == WarpDirection::Gather)
    // part (1 B) + output (16 B) per pixel; uv (8 B) + texels (16 B each) per valid pixel.
    return pixels * (1.0 + 16.0) + valid * (8.0 + 16.0 * touched);
  if (sampling == Sampling::Truncate)
    // part per pixel; uv + one atomic max (4 B each way) per valid pixel; the resolve reads
    // the winner (4 B) and writes the texel (16 B), plus the winner's colour once a texel.
    return pixels * 1.0 + valid * (8.0 + 8.0) + texels * (4.0 + 16.0 + 16.0);
  // part per pixel; uv + colour per valid pixel; 4 fixed-point read-modify-writes (8 B each way)
  // per touched texel; then the resolve reads the 32 B of accumulators, zeroes them (32 B) and
  // writes the 16 B texel.
  return pixels * 1.0 + valid * (8.0 + 16.0 + touched * 4 * 8.0) + texels * (32.0 + 32.0 + 16.0);
}

double WarpRoutine::flops(const WarpInputs& in) const {
  // Counted from the kernels' arithmetic per valid pixel: the texel position (clamps, scale:
  // 6), bilinear weights (8) and the blend or the weighted samples (4 texels x 4 values x 2),
  // the renormalisation (4 divisions, gather); the resolve's divisions per texel (splat).
  const double valid = in.uv.validCount(), texels = in.atlas.size().area();
  const bool bilinear = sampling == Sampling::Bilinear;
  if (direction == WarpDirection::Gather) return valid * (bilinear ? 6 + 8 + 32 + 4 + 4 : 6 + 2);
  if (sampling == Sampling::Truncate) return valid * 6;
  return valid * (6 + (bilinear ? 8 + 32 : 8)) + texels * (8 + 3);
}

}  // namespace tuv::bench
