#pragma once
// `tuv demo`: the README's main job on the embedded default, a `tuv synth` sequence. It runs
// the stages that exist so far on it and prints what they achieve with the true and with the
// raw UVs (and the raw UVs after `tuv extend`): texture from frame 0, every frame rendered from that one texture,
// foreground PSNR, coverage, and texel drift against the true motion.
#include <string>

#include "host/core/files.hpp"
#include "host/io/frames.hpp"
#include "host/metrics/metrics.hpp"
#include "host/synth/synth.hpp"
#include "host/warp/warp.hpp"

namespace tuv {

struct SequenceQuality {
  double coverage = 0;  // mean over frames: fraction of the foreground with a UV
  double psnr = 0;      // mean over frames: foreground PSNR of the frame rebuilt from frame 0's texture
  double worstPsnr = 0;
  DriftStats drift;  // against the true flow
};

// For a synth folder and one of its UV sequences (its gt/iuv or iuv, or any stage's output):
// the texture of frame 0 through those UVs (holes filled), every frame rendered from it through
// its own UVs, and the measures above. Work files go to `work`. With `texture` given (e.g.
// `tuv relocate`'s T_o), every frame is rendered from that one instead.
SequenceQuality measureOnSynth(const fs::path& synthDir, const fs::path& iuvDir, const fs::path& work,
                               const std::string& devices, bool quiet, const fs::path& texture = {});

// The official code's figure for one frame, per frame of a sequence: the frame splatted into a
// texture through its own UVs and rendered back through them (black where there is no UV),
// foreground PSNR over the mask; and the coverage of the mask by the UVs (UVs outside the mask
// dropped first, except with Sampling::Truncate, as --compat does).
struct FrameRebuild {
  std::string name;
  double coverage = 0, psnr = 0;
};
std::vector<FrameRebuild> selfRebuild(const fs::path& frames, const fs::path& iuv, const MaskOptions& masks,
                                      Sampling sampling, size_t maxFrames = SIZE_MAX);

struct DemoResult {
  SynthParams params;
  SequenceQuality truth, raw, extended, optimized, relocated;
  double seconds = 0;
};

DemoResult runDemo(const fs::path& out, int frames, int size, const std::string& devices, bool quiet);

}  // namespace tuv
