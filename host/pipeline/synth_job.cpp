#include "host/pipeline/synth_job.hpp"

#include <mutex>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"
#include "host/io/flow_io.hpp"
#include "host/io/frames.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/orchestrator/scheduler.hpp"
#include "host/viz/colours.hpp"
#include "host/warp/warp.hpp"

namespace tuv {

namespace {
// A few frames, each as frame | raw IUV | ground-truth IUV, at most 256 px tall.
cv::Mat contactSheet(const SynthScene& scene, const fs::path& framesDir) {
  const SynthParams& p = scene.params();
  std::vector<int> picks;
  for (int i = 0; i < std::min(p.frames, 4); ++i)
    picks.push_back(p.frames == 1 ? 0 : i * (p.frames - 1) / std::max(1, std::min(p.frames, 4) - 1));
  const double scale = std::min(1.0, 256.0 / p.height);
  std::vector<cv::Mat> rows;
  for (int t : picks) {
    const SynthFrame f = scene.frame(t);
    cv::Mat frame = readImage(framesDir / ("frame" + std::to_string(t) + ".png"));
    cv::cvtColor(frame, frame, cv::COLOR_BGRA2BGR);
    cv::Mat row;
    cv::hconcat(std::vector<cv::Mat>{frame, iuvColours(f.raw), iuvColours(f.truth)}, row);
    cv::resize(row, row, cv::Size(), scale, scale, cv::INTER_AREA);
    cv::putText(row, "frame " + std::to_string(t), {4, 14}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    rows.push_back(row);
  }
  cv::Mat sheet;
  cv::vconcat(rows, sheet);
  cv::Mat header(20, sheet.cols, CV_8UC3, cv::Scalar::all(255));
  const int third = sheet.cols / 3;
  cv::putText(header, "frame", {4, 14}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(header, "raw IUV (iuv/)", {third + 4, 14}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  cv::putText(header, "true IUV (gt/iuv/)", {2 * third + 4, 14}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  cv::vconcat(header, sheet, sheet);
  return sheet;
}

nlohmann::json metaOf(const SynthParams& p) {
  return {{"generator", "tuv synth"},
          {"version", 1},
          {"frames", p.frames},
          {"width", p.width},
          {"height", p.height},
          {"seed", p.seed},
          {"garment", p.garment},
          {"motion", p.motion},
          {"noise", p.noise},
          {"tile", p.tile},
          {"motion_period_frames", kSynthMotionPeriod},
          {"layout", "DensePose atlas: 24 tiles, 6 rows x 4 columns, column-major"},
          {"files",
           {{"frames", "frames/frameK.png: RGBA, alpha = foreground"},
            {"iuv", "iuv/frameK_IUV.png: raw DensePose-like IUV (B = I, G = U*255, R = V*255)"},
            {"gt_iuv", "gt/iuv/frameK.npy: true I, U, V, float32 H x W x 3"},
            {"gt_texture", "gt/texture.png: the constant atlas"},
            {"gt_flow", "gt/flow/frameK.flo: forward flow frame K -> K+1 (Middlebury)"},
            {"gt_occlusion", "gt/occlusion/frameK.png: 255 where frame K's pixel cannot be followed into K+1"}}}};
}
}  // namespace

SynthReport runSynth(const SynthJob& job) {
  const auto start = Clock::now();
  job.params.validate();
  selectDevices(listDevices(), effectiveDeviceSpec(job.devices));  // a bad --devices fails first
  const SynthParams& p = job.params;
  const fs::path out = job.out;
  // A folder made with other parameters is not mixed with this sequence.
  const std::string meta = metaOf(p).dump(2) + "\n";
  if (fs::exists(out / "meta.json") && readFile(out / "meta.json") != meta)
    throw InputError((out / "meta.json").string(),
                     "this folder holds a sequence made with other parameters: choose another --out or remove it");
  for (const char* dir : {"frames", "iuv", "gt/iuv", "gt/flow", "gt/occlusion"}) makeOutputFolder(out / dir);
  writeFileAtomic(out / "meta.json", meta);
  const SynthScene scene(p);
  writeImageAtomic(out / "gt" / "texture.png", toBgr8(scene.texture()));

  auto name = [](int t) { return "frame" + std::to_string(t); };
  auto done = [&](int t) {
    bool all = fs::exists(out / "frames" / (name(t) + ".png")) && fs::exists(out / "iuv" / (name(t) + "_IUV.png")) &&
               fs::exists(out / "gt" / "iuv" / (name(t) + ".npy"));
    if (t + 1 < p.frames)
      all = all && fs::exists(out / "gt" / "flow" / (name(t) + ".flo")) &&
            fs::exists(out / "gt" / "occlusion" / (name(t) + ".png"));
    return all;
  };
  std::vector<size_t> pending;
  for (int t = 0; t < p.frames; ++t)
    if (!done(t)) pending.push_back(static_cast<size_t>(t));

  SynthReport report;
  std::mutex mutex;
  auto process = [&](WarpKernels& warp, size_t frame) {
    const int t = static_cast<int>(frame);
    const SynthFrame f = scene.frame(t);
    // The frame is the true texture seen through the true UVs, by the project's own gather.
    const cv::Mat image = warp.gather(f.truth, scene.texture(), scene.atlas(), Sampling::Bilinear,
                                      Background{nullptr, cv::Scalar(1, 1, 1, 0)});
    writeImageAtomic(out / "frames" / (name(t) + ".png"), toBgra8(image));
    writeIuvNpy(out / "gt" / "iuv" / (name(t) + ".npy"), f.truth);
    writeIuvPng(out / "iuv" / (name(t) + "_IUV.png"), f.raw);
    if (t + 1 < p.frames) {
      cv::Mat flow, occlusion;
      scene.flow(t, f, scene.frame(t + 1), flow, occlusion);
      writeFlow(out / "gt" / "flow" / (name(t) + ".flo"), flow);
      writeImageAtomic(out / "gt" / "occlusion" / (name(t) + ".png"), occlusion);
    }
    const double fg = cv::countNonZero(f.mask());
    const double covered = cv::countNonZero((f.raw.part > 0) & f.mask());
    std::lock_guard<std::mutex> lock(mutex);
    if (report.rawCoverage.size() < static_cast<size_t>(p.frames)) report.rawCoverage.assign(p.frames, -1);
    report.rawCoverage[t] = fg > 0 ? covered / fg : 0;
  };
  runOnDevices("synth", job.devices, job.quiet, pending, p.frames - pending.size(), workersWith<WarpKernels>(process));
  writeImageAtomic(out / "contact_sheet.png", contactSheet(scene, out / "frames"));
  report.seconds = secondsSince(start);
  return report;
}

}  // namespace tuv
