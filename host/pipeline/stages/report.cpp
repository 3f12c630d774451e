#include "host/pipeline/stages/report.hpp"

#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "host/core/timing.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/optimize/optimizer.hpp"
#include "host/pipeline/optimize_job.hpp"
#include "host/viz/colours.hpp"
#include "host/viz/panels.hpp"

namespace tuv {

namespace {
// The mean loss curve over a folder of per-frame loss CSVs (step,total,image,first,second). A
// frame that stopped early (--tolerance) counts with its last value at the later steps, so
// every point averages every frame.
std::vector<LossRecord> meanLossCurve(const fs::path& folder) {
  std::vector<std::map<int, ObjectiveValue>> curves;
  std::set<int> steps;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    if (e.path().extension() != ".csv") continue;
    std::istringstream in(readFile(e.path()));
    std::string line;
    std::getline(in, line);  // header
    std::map<int, ObjectiveValue> curve;
    while (std::getline(in, line)) {
      int step = 0;
      double total = 0;
      ObjectiveValue v;
      if (std::sscanf(line.c_str(), "%d,%lf,%lf,%lf,%lf", &step, &total, &v.image, &v.first, &v.second) != 5) continue;
      curve[step] = v;
      steps.insert(step);
    }
    if (!curve.empty()) curves.push_back(curve);
  }
  std::vector<LossRecord> mean;
  for (int step : steps) {
    ObjectiveValue sum;
    for (const auto& c : curves) {
      auto it = c.upper_bound(step);  // the last record at or before `step`
      const ObjectiveValue& v = it == c.begin() ? c.begin()->second : std::prev(it)->second;
      sum.image += v.image / curves.size(), sum.first += v.first / curves.size(),
          sum.second += v.second / curves.size();
    }
    mean.push_back({step, sum});
  }
  return mean;
}

void writeTable(const StageContext& ctx, const EvalReport& report, double evalSeconds) {
  const fs::path dir = ctx.dir("report");
  std::ostringstream md;
  md << "# TemporalUV run: " << ctx.config.out.string() << "\n\n" << evalMarkdown(report) << "\n";
  md << "| stage | time (s, when last computed) |\n|---|---|\n";
  for (const auto& stage : makeStages()) {
    const std::string s = stage->name();
    const StageState st = readStageState(ctx.dir(s));
    if (s == "eval")
      md << "| eval | " << formatSeconds(evalSeconds) << " (the metrics; the report comes after) |\n";
    else if (!st.key.empty())
      md << "| " << s << " | " << formatSeconds(st.complete ? st.seconds : -1) << " |\n";
  }
  md << "\nContact sheets: contact_<variant>.png (input with its mask's outline | rebuilt | UVs as colours | error "
        "x4). "
        "side_by_side.mp4: input | raw | final (from T_o) | re-textured. loss.png: mean loss of the "
        "optimization over the frames.\n";
  writeFileAtomic(dir / "metrics.md", md.str());
  writeFileAtomic(dir / "metrics.json", readFile(ctx.dir("eval") / "eval.json"));
}

void writeContactSheet(const StageContext& ctx, const FrameSequence& frames, const EvalVariant& v) {
  const std::vector<fs::path> files = pairIuvFiles(frames.names(), v.iuv);
  std::vector<cv::Mat> rows;
  for (size_t i : contactFrames(frames.size())) {
    const cv::Mat image8 = frames.read(i);
    const cv::Mat mask = computeMask(image8, frames.name(i), frames.source(i), ctx.masks);
    const cv::Mat input = toBgr8(toFloat4(image8));
    const cv::Mat rebuilt = readImage(ctx.dir("eval") / v.name / "render" / (frames.name(i) + ".png"));
    UvMap uv = readIuv(files[i]);
    uv.keepInside(mask);
    rows.push_back(panelRow({{maskOutline(input, mask), "input " + frames.name(i) + " + mask"},
                             {rebuilt, v.name + " rebuilt"},
                             {iuvColours(uv), "UVs"},
                             {errorColours(rebuilt, input), "error x4"}}));
  }
  cv::Mat sheet;
  cv::vconcat(rows, sheet);
  writeImageAtomic(ctx.dir("report") / ("contact_" + v.name + ".png"), sheet);
}

void writeSideBySide(const StageContext& ctx, const FrameSequence& frames) {
  SideBySideVideo video(ctx.dir("report") / "side_by_side.mp4", ctx.config.fps);
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string name = frames.name(i) + ".png";
    video.write({{toBgr8(toFloat4(frames.read(i))), "input " + frames.name(i)},
                 {readImage(ctx.dir("eval") / "raw" / "render" / name), "raw"},
                 {readImage(ctx.dir("render") / "final_frames" / name), "final (T_o)"},
                 {readImage(ctx.dir("render") / "retextured_frames" / name), "re-textured"}});
  }
  video.finish();
}
}  // namespace

void writeRunReport(const StageContext& ctx, const std::vector<EvalVariant>& variants, const EvalReport& report,
                    double evalSeconds) {
  makeOutputFolder(ctx.dir("report"));
  writeTable(ctx, report, evalSeconds);
  const FrameSequence frames = FrameSequence::open(ctx.frames);
  for (const EvalVariant& v : variants) writeContactSheet(ctx, frames, v);
  writeSideBySide(ctx, frames);
  const std::vector<LossRecord> curve = meanLossCurve(ctx.dir("optimize") / "loss");
  writeImageAtomic(ctx.dir("report") / "loss.png",
                   plotLossCurve(curve, "optimize: mean loss over " + std::to_string(frames.size()) + " frames"));
}

}  // namespace tuv
