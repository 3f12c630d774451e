#pragma once
// Person masks estimated for a whole clip (--background estimate, and auto when a frame has no
// alpha and no backdrop): the clip's background model is learned once from frames spread over
// the clip, then each frame's mask is cut on demand (host/masks/person_mask.hpp) and kept, so a
// shard cuts only its own frames. Every per-frame job calls withClipMasks() before reading frames.
#include <string>

#include "host/io/frames.hpp"

namespace tuv {

// `options` with auto decided once for `frames` (the job's open sequence; clipMaskSource), and
// options.clip set when its masks must be estimated, with a line on stderr saying so unless
// `quiet`. `iuv`: the raw IUV (a folder, paired with the frames by name), whose
// support seeds the masks.
MaskOptions withClipMasks(const MaskOptions& options, const FrameSequence& frames, const fs::path& iuv,
                          bool quiet = false);

}  // namespace tuv
