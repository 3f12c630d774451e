#pragma once
// `tuv synth`: synthetic clothed-person sequences with ground truth, the yardstick of the later
// stages. A 2D figure of DensePose parts walks and sways in a loose garment (a flared skirt that
// swings with lag, a dress, or flared trousers) and hair; every surface point, garment and hair
// included, has a fixed place in one texture atlas, so the true UVs, the true motion (flow) and
// the true texture are known exactly. The raw IUV imitates DensePose: only the body (the legs
// inside the skirt, not the skirt), with jitter, part-boundary errors, folds, holes and spill.
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "host/core/files.hpp"
#include "host/core/params.hpp"
#include "host/core/uvmap.hpp"

namespace tuv {

constexpr int kSynthMotionPeriod = 48;  // frames per motion cycle

struct SynthParams {
  int frames = 60;
  int width = 256, height = 256;
  uint64_t seed = 1;
  std::string garment = "skirt";  // skirt | dress | trousers | none
  std::string motion = "small";   // small | large
  double noise = 1.0;             // scale of the raw IUV's defects; 0 = clean body UVs
  int tile = 200;                 // atlas tile size N (declared by the atlas, not here)
  // The parameters users set (`tuv synth`, `synth.*`).
  void declare(ParamTable& table);
  void validate() const;  // throws UsageError naming the parameter
};

// One frame of the scene, rasterised.
struct SynthFrame {
  UvMap truth;      // every foreground pixel: body, garment, hair
  UvMap raw;        // what DensePose would give: the body only, with defects
  cv::Mat element;  // CV_8UC1: 1 + index of the surface element seen at each pixel, 0 = background
  cv::Mat local;    // CV_32FC2: that element's own coordinates (s, r) at each pixel
  cv::Mat mask() const { return element > 0; }
};

class SynthScene {
 public:
  explicit SynthScene(const SynthParams& params);
  const SynthParams& params() const { return params_; }
  const AtlasLayout& atlas() const { return atlas_; }
  // The constant texture, already quantised to 8 bits (as gt/texture.png stores it), CV_32FC4.
  const cv::Mat& texture() const { return texture_; }
  SynthFrame frame(int t) const;
  // Forward flow from frame t to t+1 (CV_32FC2, pixels) and the occlusion mask (CV_8UC1, 255
  // where the pixel cannot be followed: background, hidden or off the foreground in t+1, or
  // landing within a pixel of a surface or part edge where the next UV map cannot be sampled).
  void flow(int t, const SynthFrame& a, const SynthFrame& b, cv::Mat& flow, cv::Mat& occlusion) const;

 private:
  SynthParams params_;
  AtlasLayout atlas_;
  cv::Mat texture_;
};

}  // namespace tuv
