#pragma once
// `tuv render` over a sequence: IUV + atlas -> PNG frames or a video, with the try-on options.
#include <string>

#include "host/io/frames.hpp"
#include "host/pipeline/job.hpp"
#include "host/texture/render.hpp"

namespace tuv {

struct RenderJob : SequenceJob {
  fs::path iuv, texture, out;
  fs::path frames;  // optional: background and --keep-parts
  // Optional, with frames and keepParts: IUV maps paired with the frames by name (try-on's raw
  // DensePose) whose kept parts show the frame as it is, besides those of `iuv`, with the hair around a kept head
  // (drivingKeptPixels).
  fs::path keepIuv;
  MaskOptions masks;
  RenderParams params;
  int tile = 0;  // 0 = from the texture's size; otherwise it must agree
  double fps = 25;
};
JobReport renderSequence(const RenderJob& job);

}  // namespace tuv
