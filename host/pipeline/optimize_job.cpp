#include "host/pipeline/optimize_job.hpp"

#include <cmath>
#include <cstdio>
#include <mutex>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"
#include "host/io/finished_outputs.hpp"
#include "host/io/frame_input.hpp"
#include "host/io/iuv_io.hpp"
#include "host/masks/clip_masks.hpp"
#include "host/viz/plot.hpp"

namespace tuv {

namespace {
std::string csvOf(const std::vector<LossRecord>& curve) {
  std::ostringstream s;
  s << "step,total,image,first,second\n";
  s.precision(9);
  for (const auto& r : curve)
    s << r.step << ',' << r.value.total() << ',' << r.value.image << ',' << r.value.first << ',' << r.value.second
      << '\n';
  return s.str();
}

}  // namespace

cv::Mat plotLossCurve(const std::vector<LossRecord>& curve, const std::string& title) {
  std::vector<CurveSeries> series{
      {"total", {0, 0, 0}, {}}, {"image", {200, 80, 0}, {}}, {"smoothness", {0, 120, 220}, {}}};
  for (const LossRecord& r : curve) {
    series[0].points.emplace_back(r.step, r.value.total());
    series[1].points.emplace_back(r.step, r.value.image);
    series[2].points.emplace_back(r.step, r.value.first + r.value.second);
  }
  return plotCurves(series, title);
}

namespace {
// A loss that becomes non-finite or grows 100-fold has diverged: the frame's UVs are garbage, and
// the same flags would do it to every frame. Said with the frame and the step, nothing written.
void checkConverging(const std::vector<LossRecord>& curve, const std::string& frame) {
  if (curve.empty()) return;
  const double first = curve.front().value.total();
  for (const LossRecord& r : curve) {
    const double loss = r.value.total();
    if (std::isfinite(loss) && !(loss >= 100 * first)) continue;
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "optimize: frame %s diverged: loss %.6g at step %d, %.6g at step %d (a lower --rate?)", frame.c_str(),
                  first, curve.front().step, loss, r.step);
    throw UsageError(buf);
  }
}

// What a frame writes before its IUV map: its loss curve (and its plot, --plot; its picture, --png).
std::vector<fs::path> writeBeside(const OptimizeJob& job, const std::string& name, const std::vector<LossRecord>& curve,
                                  const UvMap& out) {
  std::vector<fs::path> written{job.out / "loss" / (name + ".csv")};
  writeFileAtomic(written.back(), csvOf(curve));
  if (job.plot) {
    written.push_back(job.out / "loss" / (name + ".png"));
    writeImageAtomic(written.back(), plotLossCurve(curve, name + ": loss"));
  }
  if (job.png) {
    written.push_back(job.out / "png" / (name + "_IUV.png"));
    writeIuvPng(written.back(), out);
  }
  return written;
}
}  // namespace

OptimizeReport runOptimizeJob(const OptimizeJob& job) {
  selectDevices(listDevices(), effectiveDeviceSpec(job.devices));
  validateJob(job, [](OptimizeJob& j) -> int& { return j.tile; });
  const FrameSequence frames = FrameSequence::open(job.frames);
  // A shard's frames only: with --shard, the stage before may have made only those.
  const std::vector<fs::path> iuvFiles = pairIuvFiles(frames.names(), job.iuv, job.shard.select(frames.size()));
  const MaskOptions masks = withClipMasks(job.masks, frames, job.iuv, job.quiet);
  // Measured: two float4 atlases allocated (32 bytes a texel), up to 360 bytes per frame pixel.
  constexpr WorkerMemory kPerWorker{40, 400};
  requireFrameMemory("optimize", AtlasLayout::densePose(job.tile), frames.read(0).size(), kPerWorker,
                     job.shard.select(frames.size()).size(), selectedDevices(job.devices));
  makeOutputFolder(job.out);
  const FileLock writing = claimOutputFolder(job.out, job.record);
  // Only IUV maps in OUT itself, so that it can be the next stage's --iuv.
  makeOutputFolder(job.out / "loss");
  if (job.png) makeOutputFolder(job.out / "png");
  const AtlasLayout atlas = AtlasLayout::densePose(job.tile);
  auto outputOf = [&](size_t i) { return job.out / (frames.name(i) + ".npy"); };
  const std::vector<size_t> selected = job.shard.select(frames.size());
  std::vector<fs::path> outputs(frames.size());
  for (size_t i : selected) outputs[i] = outputOf(i);
  const std::vector<size_t> pending = pendingOf(selected, outputs);

  OptimizeReport report;
  report.frames = selected.size();
  std::mutex mutex;
  auto process = [&](UvOptimizer& optimizer, size_t i) {
    const auto start = Clock::now();
    const FrameInput in = loadFrameInput(frames, i, iuvFiles[i], masks);
    checkUvRange(in.uv, iuvFiles[i]);
    if (cv::countNonZero(in.mask) == 0) {  // nobody in the picture: an empty map, no loss curve
      writeIuvNpy(outputOf(i), in.uv);
      FinishedOutputs::record(job.out, outputOf(i));
      return;
    }
    if (in.uv.validCount() == 0) throw InputError(iuvFiles[i].string(), "no UV inside the mask to optimise");
    std::vector<LossRecord> curve;
    const UvMap out = optimizer.optimize(in.image, in.uv, atlas, job.params, &curve);
    const std::string name = frames.name(i);
    checkConverging(curve, name);
    const std::vector<fs::path> written = writeBeside(job, name, curve, out);
    writeIuvNpy(outputOf(i), out);  // last: the frame's marker
    FinishedOutputs::record(job.out, outputOf(i), written);
    OptimizeFrameStats s;
    s.lossBefore = curve.front().value.total();
    s.lossAfter = curve.back().value.total();
    s.steps = curve.back().step;
    s.seconds = secondsSince(start);
    std::lock_guard<std::mutex> lock(mutex);
    report.stats[name] = s;
  };
  report.run = runOnDevices("optimize", job.devices, job.quiet, pending, selected.size() - pending.size(),
                            workersWith<UvOptimizer>(process));
  return report;
}

void writeOptimizeJson(const fs::path& path, const OptimizeReport& report) {
  nlohmann::json frames = nlohmann::json::object();
  for (const auto& [name, s] : report.stats)
    frames[name] = {
        {"loss_before", s.lossBefore}, {"loss_after", s.lossAfter}, {"steps", s.steps}, {"seconds", s.seconds}};
  nlohmann::json j = summaryJson("optimize", report.frames, report.run);
  j["per_frame"] = frames;
  writeFileAtomic(path, j.dump(2) + "\n");
}

}  // namespace tuv
