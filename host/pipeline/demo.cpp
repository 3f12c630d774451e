#include "host/pipeline/demo.hpp"
#include "host/core/timing.hpp"

#include <cmath>

#include "host/io/flow_io.hpp"
#include "host/io/frame_input.hpp"
#include "host/io/frames.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/pipeline/extend_job.hpp"
#include "host/pipeline/optimize_job.hpp"
#include "host/pipeline/relocate_job.hpp"
#include "host/pipeline/render_job.hpp"
#include "host/pipeline/synth_job.hpp"
#include "host/pipeline/texture_job.hpp"

namespace tuv {

SequenceQuality measureOnSynth(const fs::path& synthDir, const fs::path& iuvDir, const fs::path& work,
                               const std::string& devices, bool quiet, const fs::path& texture) {
  MaskOptions alpha;
  alpha.background = "alpha";
  TextureJob tex;
  tex.frames = synthDir / "frames";
  tex.iuv = iuvDir;
  tex.out = work / "texture.png";
  tex.frame = "0";
  tex.masks = alpha;
  tex.params.fillHoles = true;
  tex.devices = devices;
  tex.quiet = quiet;
  if (texture.empty()) runTextureJob(tex);

  RenderJob render;
  render.iuv = iuvDir;
  render.texture = texture.empty() ? tex.out : texture;
  render.out = work / "render";
  render.params.background = "white";
  render.devices = devices;
  render.quiet = quiet;
  const JobReport rendered = renderSequence(render);

  const FrameSequence frames = FrameSequence::open(synthDir / "frames");
  const std::vector<fs::path> iuvFiles = pairIuvFiles(frames.names(), iuvDir);
  SequenceQuality q;
  q.worstPsnr = INFINITY;
  DriftAccumulator drift;
  UvMap previous;
  for (size_t i = 0; i < frames.size(); ++i) {
    const cv::Mat frame = frames.read(i);
    const cv::Mat mask = computeMask(frame, frames.name(i), frames.source(i), alpha);
    UvMap uv = readIuv(iuvFiles[i]);
    uv.keepInside(mask);
    const double psnr = foregroundPsnr(readImage(rendered.outputs[i]), frame, mask);
    q.psnr += psnr / frames.size();
    q.worstPsnr = std::min(q.worstPsnr, psnr);
    q.coverage += cv::countNonZero((uv.part > 0) & mask) / double(cv::countNonZero(mask)) / frames.size();
    if (i > 0) {
      const std::string flowName = frames.name(i - 1);
      drift.add(previous, uv, readFlow(synthDir / "gt" / "flow" / (flowName + ".flo")),
                readImage(synthDir / "gt" / "occlusion" / (flowName + ".png")));
    }
    previous = uv;
  }
  q.drift = drift.stats();
  return q;
}

std::vector<FrameRebuild> selfRebuild(const fs::path& framesPath, const fs::path& iuv, const MaskOptions& masks,
                                      Sampling sampling, size_t maxFrames) {
  const FrameSequence frames = FrameSequence::open(framesPath);
  const std::vector<fs::path> iuvFiles = pairIuvFiles(frames.names(), iuv);
  const auto devices = openDevices(effectiveDeviceSpec(""));
  WarpKernels warp(*devices[0]);
  const AtlasLayout atlas = AtlasLayout::densePose(200);
  std::vector<FrameRebuild> out;
  for (size_t i = 0; i < std::min(maxFrames, frames.size()); ++i) {
    const FrameInput in = loadFrameInput(frames, i, iuvFiles[i], masks, sampling != Sampling::Truncate);
    const cv::Mat texture = warp.splat(in.image, in.uv, atlas, sampling);
    const cv::Mat rebuilt =
        toBgr8(warp.gather(in.uv, texture, atlas, sampling, Background{nullptr, cv::Scalar(0, 0, 0, 1)}));
    FrameRebuild r;
    r.name = in.name;
    r.psnr = foregroundPsnr(rebuilt, toBgr8(in.image), in.mask);
    r.coverage = cv::countNonZero((in.uv.part > 0) & in.mask) / double(std::max(1, cv::countNonZero(in.mask)));
    out.push_back(r);
  }
  return out;
}

DemoResult runDemo(const fs::path& out, int frames, int size, const std::string& devices, bool quiet) {
  const auto start = Clock::now();
  SynthJob synth;
  synth.params.frames = frames;
  synth.params.width = synth.params.height = size;
  synth.out = out / "input";
  synth.devices = devices;
  synth.quiet = quiet;
  runSynth(synth);
  DemoResult r;
  r.params = synth.params;
  r.truth = measureOnSynth(synth.out, synth.out / "gt" / "iuv", out / "truth", devices, quiet);
  r.raw = measureOnSynth(synth.out, synth.out / "iuv", out / "raw", devices, quiet);
  ExtendJob extend;
  extend.frames = synth.out / "frames";
  extend.iuv = synth.out / "iuv";
  extend.out = out / "extended" / "iuv";
  extend.masks.background = "alpha";
  extend.quiet = quiet;
  runExtendJob(extend);
  r.extended = measureOnSynth(synth.out, extend.out, out / "extended", devices, quiet);
  OptimizeJob optimize;
  optimize.frames = synth.out / "frames";
  optimize.iuv = extend.out;
  optimize.out = out / "optimized" / "iuv";
  optimize.masks.background = "alpha";
  optimize.plot = true;
  optimize.devices = devices;
  optimize.quiet = quiet;
  runOptimizeJob(optimize);
  r.optimized = measureOnSynth(synth.out, optimize.out, out / "optimized", devices, quiet);
  RelocateJob relocate;
  relocate.frames = synth.out / "frames";
  relocate.iuv = optimize.out;
  relocate.out = out / "relocated" / "iuv";
  relocate.masks.background = "alpha";
  relocate.devices = devices;
  relocate.quiet = quiet;
  const RelocateReport relocated = runRelocateJob(relocate);
  r.relocated = measureOnSynth(synth.out, relocate.out, out / "relocated", devices, quiet, relocated.texture);
  r.seconds = secondsSince(start);
  return r;
}

}  // namespace tuv
