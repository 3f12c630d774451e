#pragma once
// `tuv synth` into a folder: the scene of host/synth/synth.hpp rendered frame by frame on the
// devices, with its ground truth, resumable.
#include <string>
#include <vector>

#include "host/core/files.hpp"
#include "host/pipeline/job.hpp"
#include "host/synth/synth.hpp"

namespace tuv {

// What `tuv synth` wrote and measured.
struct SynthReport {
  std::vector<double> rawCoverage;  // per frame: fraction of the foreground with a raw UV
  double seconds = 0;
};

struct SynthJob : SequenceJob {
  SynthParams params;
  fs::path out;
};

// Writes OUT/frames/, OUT/iuv/, OUT/gt/{texture.png,iuv/,flow/,occlusion/}, OUT/meta.json and
// OUT/contact_sheet.png. Frames are drawn by the project's own gather kernel on the devices.
SynthReport runSynth(const SynthJob& job);

}  // namespace tuv
