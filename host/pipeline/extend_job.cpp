#include "host/pipeline/extend_job.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"
#include "host/io/finished_outputs.hpp"
#include "host/io/frame_input.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/masks/clip_masks.hpp"
#include "host/runtime/opencl.hpp"

namespace tuv {

namespace {
// Nobody in the picture (an empty mask): nothing to extend, an empty map. An error of the
// extension names the frame's raw IUV, `file`: bad input for this frame.
UvMap extendOrEmpty(const UvMap& raw, const cv::Mat& mask, const cv::Mat& labels, const ExtendParams& params,
                    ExtendStats& stats, const fs::path& file) {
  if (cv::countNonZero(mask) == 0) return UvMap(raw.width(), raw.height());
  try {
    return extendUv(raw, mask, labels, params, &stats);
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {
    throw InputError(file.string(), e.what());
  }
}

// The raw IUV of `file` as extend takes it: checked here, on the user's file (later stages would
// name their own), and with --black-is-spill its pixels on black frame pixels dropped.
void checkRawIuv(const ExtendJob& job, FrameInput& in, const fs::path& file) {
  UvMap& raw = in.uv;
  checkUvRange(raw, file);
  if (job.params.singleChart && raw.maxPart() > 1)
    throw InputError(file.string(),
                     "--layout single expects part 1 (or 0) everywhere, found part " + std::to_string(raw.maxPart()));
  if (job.blackRawIsSpill) {
    std::vector<cv::Mat> ch;
    cv::split(in.image, ch);
    raw.part.setTo(0, (ch[0] + ch[1] + ch[2]) == 0);
    raw.uv.setTo(cv::Scalar(0, 0), raw.part == 0);
  }
}

// A frame's label map (--labels): 8-bit, one channel, the frame's size, labels 0..24.
cv::Mat readLabels(const fs::path& file, cv::Size frame) {
  const cv::Mat labels = readImage(file);
  if (labels.channels() != 1 || labels.depth() != CV_8U || labels.size() != frame)
    throw InputError(file.string(), "a label map must be an 8-bit, 1-channel image of the frame's size");
  double maxLabel = 0;
  cv::minMaxLoc(labels, nullptr, &maxLabel);
  if (maxLabel > kMaxPart) throw InputError(file.string(), "label above 24");
  return labels;
}
}  // namespace

// ------------------------------------------------------------------ the sequence job

ExtendReport runExtendJob(const ExtendJob& job) {
  const auto start = Clock::now();
  validateJob(job, [](ExtendJob& j) -> int& { return j.params.tile; });
  if (!job.devices.empty()) selectDevices(listDevices(), effectiveDeviceSpec(job.devices));
  const FrameSequence frames = FrameSequence::open(job.frames);
  const std::vector<fs::path> iuvFiles = pairIuvFiles(frames.names(), job.iuv);
  const MaskOptions masks = withClipMasks(job.masks, frames, job.iuv, job.quiet);
  // Measured: 1 byte per atlas texel and 40 per frame pixel per thread; rounded up.
  constexpr WorkerMemory kPerThread{4, 64};
  requireFrameMemory("extend", AtlasLayout::densePose(job.params.tile), frames.read(0).size(), kPerThread,
                     job.shard.select(frames.size()).size(), {},
                     static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  makeOutputFolder(job.out);
  const FileLock writing = claimOutputFolder(job.out, job.record);
  if (job.png) makeOutputFolder(job.out / "png");
  auto outputOf = [&](size_t i) { return job.out / (frames.name(i) + ".npy"); };
  const std::vector<size_t> selected = job.shard.select(frames.size());
  std::vector<fs::path> outputs(frames.size());
  for (size_t i : selected) outputs[i] = outputOf(i);
  auto pictureOf = [&](size_t i) { return job.out / "png" / (frames.name(i) + "_IUV.png"); };
  // --png is not in the flags record: a rerun with it adds the pictures a run without it left out.
  const std::vector<size_t> pending = pendingOf(selected, outputs, [&](size_t i) {
    return job.png ? std::vector<fs::path>{pictureOf(i)} : std::vector<fs::path>{};
  });

  ExtendReport report;
  report.frames = selected.size();
  report.skipped = selected.size() - pending.size();
  std::mutex mutex;
  auto process = [&](size_t i) {
    FrameInput in = loadFrameInput(frames, i, iuvFiles[i], masks);  // raw UVs outside the mask dropped
    UvMap& raw = in.uv;
    checkRawIuv(job, in, iuvFiles[i]);
    const cv::Mat labels =
        job.labels.empty() ? cv::Mat() : readLabels(job.labels / (frames.name(i) + ".png"), raw.size());
    ExtendStats stats;
    const UvMap extended = extendOrEmpty(raw, in.mask, labels, job.params, stats, iuvFiles[i]);
    std::vector<fs::path> written;
    if (job.png) {
      written.push_back(pictureOf(i));
      writeIuvPng(written.back(), extended);
    }
    writeIuvNpy(outputOf(i), extended);  // last: the frame's marker
    FinishedOutputs::record(job.out, outputOf(i), written);
    std::lock_guard<std::mutex> lock(mutex);
    report.stats[frames.name(i)] = stats;
  };
  // Frames in parallel, one per core; a lone frame spreads its fronts over the cores instead.
  const int threads = static_cast<int>(
      std::min<size_t>(std::max<size_t>(pending.size(), 1), std::max(1u, std::thread::hardware_concurrency())));
  report.processed = runOnCpu("extend", threads, job.quiet, pending, report.skipped, cpuWorkers(process)).processed;
  report.seconds = secondsSince(start);
  return report;
}

void writeExtendJson(const fs::path& path, const ExtendReport& report) {
  nlohmann::json frames = nlohmann::json::object();
  for (const auto& [name, s] : report.stats)
    frames[name] = {{"coverage_before", s.coverageBefore},
                    {"coverage_after", s.coverageAfter},
                    {"points_added", s.pointsAdded},
                    {"moved_to_free_texels", s.movedToFreeTexels},
                    {"fronts", s.fronts},
                    {"solver_iterations_mean", s.meanIterations},
                    {"solver_iterations_max", s.maxIterations},
                    {"force_mean", s.meanForce},
                    {"force_max", s.maxForce},
                    {"seconds_labelling", s.labelSeconds},
                    {"cpu_seconds_extrapolation", s.extrapolateSeconds},
                    {"cpu_seconds_solve", s.solveSeconds}};
  nlohmann::json j = {{"command", "extend"},       {"frames", report.frames},   {"processed", report.processed},
                      {"skipped", report.skipped}, {"seconds", report.seconds}, {"per_frame", frames}};
  writeFileAtomic(path, j.dump(2) + "\n");
}

}  // namespace tuv
