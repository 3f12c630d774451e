#pragma once
// `tuv texture` over a sequence: frames + IUV -> an atlas per frame, or one frame's atlas.
#include <string>

#include "host/io/frames.hpp"
#include "host/pipeline/job.hpp"
#include "host/texture/texture.hpp"

namespace tuv {

struct TextureJob : SequenceJob {
  fs::path frames, iuv, out;
  MaskOptions masks;
  TextureParams params;
  std::string frame;  // "" = an atlas per frame into the folder `out`; else one frame (index or name)
};
JobReport runTextureJob(const TextureJob& job);

}  // namespace tuv
