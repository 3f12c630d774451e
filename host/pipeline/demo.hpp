#pragma once
// `tuv demo`: the embedded default until `tuv synth` exists. A small generated sequence (a
// jointed figure of DensePose parts, swaying, textured from a patterned atlas) is written to
// disk, then the real commands' code runs on it: texture extraction from frame 0 and rendering
// of every frame from that one texture, with the foreground PSNR of each rebuilt frame.
#include <string>
#include <vector>

#include "host/common/files.hpp"
#include "host/io/uvmap.hpp"

namespace tuv {

struct DemoSequence {
  AtlasLayout atlas;
  cv::Mat texture;            // CV_32FC4, fully covered
  std::vector<UvMap> uv;      // ground-truth UVs per frame
  std::vector<cv::Mat> frames;  // CV_8UC3, white background
};

// Deterministic: the same arguments give the same bytes.
DemoSequence makeDemoSequence(int frames, int size, int tile);
cv::Mat demoTexture(const AtlasLayout& atlas);  // a patterned atlas (checks, stripes, gradients)

struct DemoResult {
  std::vector<double> psnr;  // per frame, foreground, rebuilt vs input
  double textureCoverage = 0;
  double seconds = 0;
};

DemoResult runDemo(const fs::path& out, int frames, int size, const std::string& devices, bool quiet);

}  // namespace tuv
