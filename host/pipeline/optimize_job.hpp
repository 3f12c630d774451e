#pragma once
// `tuv optimize` over a sequence: each frame's UVs (usually `tuv extend` output) optimised on
// the devices (host/optimize/optimizer.hpp), frames split by the scheduler, resumable. Per
// frame: OUT/<frame>.npy, OUT/loss/<frame>.csv (step, total, image, first, second), with `plot`
// OUT/loss/<frame>.png, with `png` OUT/png/<frame>_IUV.png.
#include <map>
#include <string>

#include "host/io/frames.hpp"
#include "host/io/output_record.hpp"
#include "host/optimize/optimizer.hpp"
#include "host/orchestrator/scheduler.hpp"
#include "host/pipeline/job.hpp"

namespace tuv {

struct OptimizeJob : SequenceJob {
  fs::path frames, iuv, out;
  MaskOptions masks;
  OptimizeParams params;
  int tile = 200;
  bool png = false, plot = false;

  // The stage's parameters (`tuv optimize`, `optimize.*`).
  void declare(ParamTable& table) { params.declare(table); }
};

struct OptimizeFrameStats {
  double lossBefore = 0, lossAfter = 0;
  int steps = 0;
  double seconds = 0;
};

struct OptimizeReport {
  size_t frames = 0;
  RunSummary run;
  std::map<std::string, OptimizeFrameStats> stats;
};

OptimizeReport runOptimizeJob(const OptimizeJob& job);
void writeOptimizeJson(const fs::path& path, const OptimizeReport& report);

// A loss curve as a picture (log scale), for people.
cv::Mat plotLossCurve(const std::vector<LossRecord>& curve, const std::string& title);

}  // namespace tuv
