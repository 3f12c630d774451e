#include "host/pipeline/optimize_stage.hpp"

#include <chrono>
#include <cmath>
#include <mutex>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "host/common/errors.hpp"
#include "host/io/iuv_io.hpp"
#include "host/pipeline/frame_input.hpp"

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
  const int w = 640, h = 360, left = 70, right = 20, top = 30, bottom = 40;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar::all(255));
  cv::putText(img, title, {left, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (curve.size() < 2) return img;
  double lo = INFINITY, hi = 0;
  for (const auto& r : curve)
    for (double v : {r.value.total(), r.value.image, r.value.first + r.value.second})
      if (v > 0) lo = std::min(lo, v), hi = std::max(hi, v);
  if (!(hi > lo)) hi = lo * 10;
  const double l0 = std::floor(std::log10(lo)), l1 = std::ceil(std::log10(hi));
  const int last = curve.back().step;
  auto at = [&](int step, double v) {
    const double fx = last > 0 ? double(step) / last : 0, fy = (std::log10(std::max(v, lo)) - l0) / (l1 - l0);
    return cv::Point(left + static_cast<int>(fx * (w - left - right)), h - bottom - static_cast<int>(fy * (h - top - bottom)));
  };
  cv::rectangle(img, {left, top}, {w - right, h - bottom}, cv::Scalar(0, 0, 0));
  for (double d = l0; d <= l1; ++d) {
    const cv::Point p = at(0, std::pow(10.0, d));
    cv::line(img, p, {w - right, p.y}, cv::Scalar(220, 220, 220));
    cv::putText(img, "1e" + std::to_string(static_cast<int>(d)), {8, p.y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(img, "step " + std::to_string(last), {w - right - 80, h - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  const struct {
    const char* name;
    cv::Scalar colour;
    int which;
  } series[] = {{"total", {0, 0, 0}, 0}, {"image", {200, 80, 0}, 1}, {"smoothness", {0, 120, 220}, 2}};
  int legendY = top + 15;
  for (const auto& s : series) {
    for (size_t i = 1; i < curve.size(); ++i) {
      auto value = [&](const LossRecord& r) {
        return s.which == 0 ? r.value.total() : s.which == 1 ? r.value.image : r.value.first + r.value.second;
      };
      cv::line(img, at(curve[i - 1].step, value(curve[i - 1])), at(curve[i].step, value(curve[i])), s.colour, 2,
               cv::LINE_AA);
    }
    cv::putText(img, s.name, {w - right - 90, legendY}, cv::FONT_HERSHEY_SIMPLEX, 0.45, s.colour, 1, cv::LINE_AA);
    legendY += 16;
  }
  return img;
}

OptimizeReport runOptimizeJob(const OptimizeJob& job) {
  selectDevices(listDevices(), effectiveDeviceSpec(job.devices));
  if (job.params.method != "adam" && job.params.method != "gd")
    throw UsageError("--method must be adam or gd, not '" + job.params.method + "'");
  const FrameSequence frames = FrameSequence::open(job.frames);
  // A shard's frames only: with --shard, the stage before may have made only those.
  const std::vector<fs::path> iuvFiles = pairIuvFiles(frames.names(), job.iuv, job.shard.select(frames.size()));
  makeOutputFolder(job.out);
  claimOutputFolder(job.out, job.record);
  // Only IUV maps in OUT itself, so that it can be the next stage's --iuv.
  makeOutputFolder(job.out / "loss");
  if (job.png) makeOutputFolder(job.out / "png");
  const AtlasLayout atlas = AtlasLayout::densePose(job.tile);
  auto outputOf = [&](size_t i) { return job.out / (frames.name(i) + ".npy"); };
  const std::vector<size_t> selected = job.shard.select(frames.size());
  std::vector<size_t> pending;
  for (size_t i : selected)
    if (!fs::exists(outputOf(i))) pending.push_back(i);

  OptimizeReport report;
  report.frames = selected.size();
  std::mutex mutex;
  auto process = [&](UvOptimizer& optimizer, size_t i) {
    const auto start = std::chrono::steady_clock::now();
    const FrameInput in = loadFrameInput(frames, i, iuvFiles[i], job.masks);
    checkUvRange(in.uv, iuvFiles[i]);
    if (in.uv.validCount() == 0) throw InputError(iuvFiles[i].string(), "no UV inside the mask to optimise");
    std::vector<LossRecord> curve;
    const UvMap out = optimizer.optimize(in.image, in.uv, atlas, job.params, &curve);
    const std::string name = frames.name(i);
    writeFileAtomic(job.out / "loss" / (name + ".csv"), csvOf(curve));
    if (job.plot) writeImageAtomic(job.out / "loss" / (name + ".png"), plotLossCurve(curve, name + ": loss"));
    if (job.png) writeIuvPng(job.out / "png" / (name + "_IUV.png"), out);
    writeIuvNpy(outputOf(i), out);  // last: its presence marks the frame done
    OptimizeFrameStats s;
    s.lossBefore = curve.front().value.total();
    s.lossAfter = curve.back().value.total();
    s.steps = curve.back().step;
    s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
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
    frames[name] = {{"loss_before", s.lossBefore}, {"loss_after", s.lossAfter}, {"steps", s.steps}, {"seconds", s.seconds}};
  nlohmann::json j = {{"command", "optimize"}, {"frames", report.frames}, {"processed", report.run.processed},
                      {"skipped", report.run.skipped}, {"seconds", report.run.seconds},
                      {"frames_per_device", report.run.framesPerDevice}, {"per_frame", frames}};
  writeFileAtomic(path, j.dump(2) + "\n");
}

}  // namespace tuv
