#pragma once
// What a per-frame stage reads for one frame: the image, its mask, and its UV map with the
// UVs outside the mask dropped (raw UVs outside the silhouette are not trusted).
#include <string>

#include "host/core/uvmap.hpp"
#include "host/io/frames.hpp"

namespace tuv {

struct FrameInput {
  std::string name;
  cv::Mat image;  // CV_32FC4 in [0,1]
  cv::Mat mask;   // CV_8UC1, 255 = foreground
  UvMap uv;
};

// Throws InputError naming the file when the IUV and the frame differ in size. With
// dropOutsideMask false the UVs are kept as given (the official code's behaviour, --compat).
FrameInput loadFrameInput(const FrameSequence& frames, size_t i, const fs::path& iuvFile, const MaskOptions& masks,
                          bool dropOutsideMask = true);

// Throws InputError naming `file` when a UV lies outside [0, 1] (or is NaN).
void checkUvRange(const UvMap& uv, const fs::path& file);

}  // namespace tuv
