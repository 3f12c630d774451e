#include "host/pipeline/texture_job.hpp"

#include <mutex>
#include <optional>

#include "host/core/errors.hpp"
#include "host/io/finished_outputs.hpp"
#include "host/io/iuv_io.hpp"
#include "host/masks/clip_masks.hpp"

namespace tuv {

JobReport runTextureJob(const TextureJob& job) {
  checkDeviceSpec(job.devices);
  const FrameSequence frames = FrameSequence::open(job.frames);
  const std::vector<fs::path> iuvFiles = pairIuvFiles(frames.names(), job.iuv);
  const MaskOptions masks = withClipMasks(job.masks, frames, job.iuv, job.quiet);
  // Measured: 69 bytes per atlas texel and 57 per frame pixel.
  constexpr WorkerMemory kPerWorker{76, 64};
  requireFrameMemory("texture", job.params.atlas, frames.read(0).size(), kPerWorker,
                     job.frame.empty() ? job.shard.select(frames.size()).size() : 1, selectedDevices(job.devices));
  JobReport report;
  std::vector<fs::path> outputs(frames.size());
  std::vector<size_t> selected;
  const bool toFile = lowerExtension(job.out) == ".png";
  if (!job.frame.empty()) {
    const size_t k = findFrame(frames, job.frame);
    if (!toFile)
      makeOutputFolder(job.out);
    else if (job.out.has_parent_path())
      makeOutputFolder(job.out.parent_path());
    outputs[k] = toFile ? job.out : job.out / (frames.name(k) + ".png");
    selected = {k};
  } else {
    if (lowerExtension(job.out) == ".png")
      throw UsageError("--out " + job.out.string() + ": one file for " + std::to_string(frames.size()) +
                       " atlases; give a folder, or --frame K for one atlas");
    makeOutputFolder(job.out);
    for (size_t i = 0; i < frames.size(); ++i) outputs[i] = job.out / (frames.name(i) + ".png");
    selected = job.shard.select(frames.size());
  }
  report.frames = selected.size();
  // As render: a folder keeps the flags that made its atlases; one .png file is always redone.
  const FileLock writing = toFile ? FileLock() : claimOutputFolder(job.out, job.record);
  const std::vector<size_t> pending = toFile ? selected : pendingOf(selected, outputs);
  std::mutex mutex;
  auto process = [&](WarpKernels& warp, size_t i) {
    const FrameInput in = loadFrameInput(frames, i, iuvFiles[i], masks, job.params.dropOutsideMask);
    const cv::Mat texture = extractTexture(warp, in, job.params);
    writeTexture(outputs[i], texture);
    if (!toFile) FinishedOutputs::record(job.out, outputs[i]);
    std::lock_guard<std::mutex> lock(mutex);
    report.coverage[frames.name(i)] = textureCoverage(texture);
  };
  report.run = runOnDevices("texture", job.devices, job.quiet, pending, selected.size() - pending.size(),
                            workersWith<WarpKernels>(process));
  for (size_t i : selected) report.outputs.push_back(outputs[i]);
  return report;
}

}  // namespace tuv
