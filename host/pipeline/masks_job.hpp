#pragma once
// `tuv masks` (and the masks stage of `tuv run`): each frame's person mask as the other stages
// will use it (--masks, alpha, a backdrop, or estimated from the frames and the raw IUV), so that
// a person can check them before a long run.
//   OUT/<frame>.png        255 = the person
//   OUT/contact_sheet.png  each mask's outline over its frame, with the fraction it covers
#include <string>
#include <vector>

#include "host/pipeline/job.hpp"

namespace tuv {

struct MasksJob : SequenceJob {
  fs::path frames, iuv, out;
  MaskOptions masks;
};

struct MasksReport {
  size_t frames = 0;
  std::string source;              // where the first frame's mask came from (host/io/frames.hpp maskSource)
  double meanCover = 0;            // mean fraction of the frame the masks cover
  double seconds = 0;              // the time it took, per frame
  std::vector<std::string> large;  // frames whose mask covers more than 60 % of the frame
  std::vector<std::string> empty;  // not estimated (the estimate warns itself): frames with an empty IUV
};
MasksReport runMasks(const MasksJob& job);

}  // namespace tuv
