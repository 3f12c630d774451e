#include "host/pipeline/eval_job.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/core/files.hpp"
#include "host/core/parallel.hpp"
#include "host/core/timing.hpp"
#include "host/io/flow_io.hpp"
#include "host/io/frame_input.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/masks/clip_masks.hpp"
#include "host/metrics/lpips.hpp"
#include "host/texture/render.hpp"
#include "host/texture/texture.hpp"
#include "host/viz/panels.hpp"

namespace tuv {

namespace {
std::pair<std::string, std::string> splitSpec(const std::string& spec, const std::string& flag) {
  const size_t eq = spec.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size())
    throw UsageError(flag + " " + spec + ": expected NAME=PATH");
  const std::string name = spec.substr(0, eq);
  // OUT/<name>/ holds its outputs: no path (a/b) and no leading dot (., .., .x) may leave OUT or hide there.
  if (name.find_first_of("/\\ ") != std::string::npos || name[0] == '.')
    throw UsageError(flag + " " + spec + ": a variant name is one word, not starting with a dot (it names a folder)");
  return {name, spec.substr(eq + 1)};
}

// A UV variant's frame: rendered from `atlasImage` over the input frame. The person is what is
// measured: inside the mask, a pixel without a UV stays black (as the official renders are),
// outside it the input frame shows.
cv::Mat renderVariant(WarpKernels& warp, const FrameInput& in, const cv::Mat& atlasImage, const RenderParams& render) {
  cv::Mat out = toBgr8(renderFrame(warp, in.uv, atlasImage, render, &in));
  out.setTo(cv::Scalar::all(0), (in.uv.part == 0) & in.mask);
  return out;
}

constexpr double kPsnrCap = 100;  // dB: an exact frame, for the means
}  // namespace

EvalVariant parseUvVariant(const std::string& spec) {
  auto [name, rest] = splitSpec(spec, "--uv");
  EvalVariant v;
  v.name = name;
  const size_t comma = rest.find(',');
  v.iuv = rest.substr(0, comma);
  if (comma != std::string::npos) v.texture = rest.substr(comma + 1);
  return v;
}

EvalVariant parseRenderVariant(const std::string& spec) {
  auto [name, rest] = splitSpec(spec, "--renders");
  EvalVariant v;
  v.name = name;
  v.renders = rest;
  return v;
}

namespace {
void checkVariantNames(const EvalJob& job) {
  if (job.variants.empty()) throw UsageError("nothing to evaluate: give --uv NAME=DIR and/or --renders NAME=DIR");
  for (size_t a = 0; a < job.variants.size(); ++a)
    for (size_t b = a + 1; b < job.variants.size(); ++b)
      if (job.variants[a].name == job.variants[b].name)
        throw UsageError("two variants are named " + job.variants[a].name);
}

// Ground truth for drift: an explicit synth folder, or the one --frames sits in; empty: none.
fs::path groundTruthFolder(const EvalJob& job) {
  fs::path gt = job.groundTruth;
  if (gt.empty() && fs::exists(job.frames.parent_path() / "gt" / "flow")) gt = job.frames.parent_path();
  if (!gt.empty() && !fs::exists(gt / "gt" / "flow"))
    throw InputError(gt.string(), "no gt/flow folder: not a `tuv synth` output");
  return gt;
}

// A render variant's frame for each input frame, found by name.
std::vector<fs::path> renderedFrames(const EvalVariant& v, const FrameSequence& frames) {
  const FrameSequence renders = FrameSequence::open(v.renders);
  std::vector<fs::path> files;
  for (const auto& name : frames.names()) {
    size_t k = 0;
    while (k < renders.size() && renders.name(k) != name) ++k;
    if (k == renders.size()) throw InputError(v.renders.string(), "no rendered frame named " + name);
    files.push_back(renders.source(k));
  }
  return files;
}

// Everything a run reads, checked before any work.
struct EvalInputs {
  FrameSequence frames;
  AtlasLayout atlas;                         // of a --tile tile
  fs::path gt;                               // a `tuv synth` folder for drift, or empty
  std::vector<std::vector<fs::path>> files;  // per variant, per frame: its IUV file or rendered frame
  std::unique_ptr<LpipsModel> lpips;         // null: LPIPS and tLP unavailable
  cv::Mat retexture;                         // the video's atlas, or empty
  MaskOptions masks;                         // the job's, with the clip's estimated masks when it needs them
};

// The UVs whose support seeds estimated masks: the first variant given as UVs (the raw one in
// `tuv run`).
fs::path supportIuv(const EvalJob& job) {
  for (const auto& v : job.variants)
    if (!v.iuv.empty()) return v.iuv;
  if (job.masks.folder.empty() && job.masks.background == "estimate")
    throw UsageError("--background estimate needs a variant given as UVs (NAME=IUV_DIR): its support seeds the masks");
  return {};
}

EvalInputs checkEvalInputs(const EvalJob& job) {
  checkVariantNames(job);
  EvalInputs in{
      FrameSequence::open(job.frames), AtlasLayout::densePose(job.tile), groundTruthFolder(job), {}, {}, {}, {}};
  for (const auto& v : job.variants) {
    if (!v.iuv.empty()) {
      in.files.push_back(pairIuvFiles(in.frames.names(), v.iuv));
      if (!v.texture.empty()) readTexture(v.texture);
    } else {
      in.files.push_back(renderedFrames(v, in.frames));
    }
  }
  in.masks = withClipMasks(job.masks, in.frames, supportIuv(job), job.quiet);
  if (!job.lpips.empty()) in.lpips = std::make_unique<LpipsModel>(job.lpips);
  if (!job.retexture.empty()) in.retexture = readTexture(job.retexture);
  if (!job.video.empty() && lowerExtension(job.video) != ".mp4" && lowerExtension(job.video) != ".avi")
    throw UsageError("--video " + job.video.string() + ": give an .mp4 or .avi file");
  return in;
}

// tOF's flows between consecutive input frames, the same for every variant: made once by the
// first variant to ask (the others, on their threads, wait for it) unless they would take over
// 1 GiB (a long high-resolution sequence).
class InputFlows {
 public:
  explicit InputFlows(const FrameSequence& frames) : flows_(frames.size()), made_(frames.size()) {
    const cv::Size frameSize = frames.read(0).size();
    keep_ = double(frames.size()) * frameSize.area() * 8 <= double(1 << 30);
  }
  // The flow from input frame i - 1 (`prev`) to frame i (`cur`).
  cv::Mat into(size_t i, const cv::Mat& prev, const cv::Mat& cur) {
    if (!keep_) return tofFlow(prev, cur);
    std::call_once(made_[i], [&] { flows_[i] = tofFlow(prev, cur); });
    return flows_[i];
  }

 private:
  std::vector<cv::Mat> flows_;
  std::vector<std::once_flag> made_;
  bool keep_ = false;
};

RenderParams renderFrom(const cv::Mat& atlasImage, const std::string& atlasName) {
  RenderParams render;
  render.atlas = AtlasLayout::fromAtlasSize(atlasImage.size(), atlasName);
  render.background = "frames";
  return render;
}

// Frame i of a UV variant, its UVs kept inside the mask.
FrameInput loadUvFrame(const EvalInputs& inputs, size_t vi, size_t i) {
  FrameInput in = loadFrameInput(inputs.frames, i, inputs.files[vi][i], inputs.masks, false);
  in.uv.keepInside(in.mask);
  return in;
}

// Frame i of a render variant: the rendered frame (`out`, BGR) and the input frame and mask it
// is measured against.
FrameInput loadRenderedFrame(const EvalInputs& inputs, size_t vi, size_t i, cv::Mat& out) {
  const FrameSequence& frames = inputs.frames;
  const fs::path& file = inputs.files[vi][i];
  const cv::Mat image8 = frames.read(i);
  FrameInput in;
  in.image = toFloat4(image8);
  in.mask = computeMask(image8, frames.name(i), frames.source(i), inputs.masks);
  out = readImage(file);
  if (out.size() != image8.size())
    throw InputError(file.string(), "is " + std::to_string(out.cols) + "x" + std::to_string(out.rows) +
                                        " but its frame " + frames.source(i) + " is " + std::to_string(image8.cols) +
                                        "x" + std::to_string(image8.rows));
  if (out.channels() == 4) cv::cvtColor(out, out, cv::COLOR_BGRA2BGR);
  return in;
}

// One frame's measures: its row of frames.csv, and its terms of the variant's means (NaN: the
// frame does not count for that measure).
struct FrameMeasures {
  double psnrForeground = NAN, psnr = NAN, ssim = NAN, tof = NAN, tdiff = NAN, coverage = NAN;
  double lpips = NAN, tlp = NAN;  // the frame's LPIPS distance, and its tLP term
};

// A run of one variant's frames [begin, end): each frame's measures, and the drift between them.
struct FrameRun {
  size_t variant = 0, begin = 0, end = 0;
  std::vector<FrameMeasures> frames;
  DriftAccumulator drift;
  double seconds = 0;
};

// One variant's measures over a run of frames in order. A run that starts after frame 0 is first
// shown the frame before it (`prime`), whose measures belong to the run before.
class VariantMeter {
 public:
  VariantMeter(const EvalJob& job, const EvalInputs& inputs, InputFlows& flows, bool isUv, const AtlasLayout& atlas)
      : inputs_(inputs),
        flows_(flows),
        isUv_(isUv),
        atlas_(atlas),
        // Drift in texels of a --tile tile (UV units, whatever atlas a variant is rendered from),
        // the part-change penalty a tenth of it.
        drift_(DriftOptions{job.tile, job.tile / 10.0}) {}

  // Frame i as the one before the run: what the first frame's temporal measures compare with.
  void prime(const FrameInput& in, const cv::Mat& out) {
    if (isUv_) curPositions_ = texelPixelPositions(in.uv, atlas_);
    keep(in, out, toBgr8(in.image));
  }

  // Frame i: `out` is the variant's frame, `in` the input frame (and, for a UV variant, its UVs).
  FrameMeasures add(size_t i, const FrameInput& in, const cv::Mat& out) {
    FrameMeasures f;
    const cv::Mat ref = toBgr8(in.image);
    f.psnrForeground = foregroundPsnr(out, ref, in.mask);
    f.psnr = foregroundPsnr(out, ref, cv::Mat(ref.size(), CV_8UC1, cv::Scalar(255)));
    f.ssim = ssim(out, ref);
    if (isUv_ && cv::countNonZero(in.mask) > 0)  // as fg PSNR: a frame with nobody in it does not count
      f.coverage = cv::countNonZero((in.uv.part > 0) & in.mask) / double(cv::countNonZero(in.mask));
    if (inputs_.lpips) addLpips(i, out, ref, f);
    if (i > 0) {
      f.tof = flowDistance(tofFlow(prevOut_, out), flows_.into(i, prevRef_, ref));
      if (isUv_) f.tdiff = addTemporalDifference(i, in.uv, out);
    }
    if (isUv_ && i == 0) curPositions_ = texelPixelPositions(in.uv, atlas_);
    keep(in, out, ref);
    return f;
  }

  const DriftAccumulator& drift() const { return drift_; }

 private:
  void keep(const FrameInput& in, const cv::Mat& out, const cv::Mat& ref) {
    prevOut_ = out;
    prevRef_ = ref;
    prevUv_ = in.uv;
    prevPositions_ = curPositions_;
  }

  void addLpips(size_t i, const cv::Mat& out, const cv::Mat& ref, FrameMeasures& f) {
    LpipsModel& lpips = *inputs_.lpips;
    static std::mutex oneAtATime;  // one network, several threads
    std::lock_guard<std::mutex> lock(oneAtATime);
    f.lpips = lpips.distance(out, ref);
    if (i > 0) f.tlp = std::abs(lpips.distance(prevOut_, out) - lpips.distance(prevRef_, ref));
  }

  // T-diff between frames i - 1 and i, and the texel drift against the true flow; returns T-diff.
  double addTemporalDifference(size_t i, const UvMap& uv, const cv::Mat& out) {
    curPositions_ = texelPixelPositions(uv, atlas_);
    const double td = temporalDifference(prevPositions_, curPositions_, uv, prevOut_, out, atlas_).mean;
    if (!inputs_.gt.empty()) {
      const fs::path gt = inputs_.gt / "gt";
      const std::string flowName = inputs_.frames.name(i - 1);
      drift_.add(prevUv_, uv, readFlow(gt / "flow" / (flowName + ".flo")),
                 readImage(gt / "occlusion" / (flowName + ".png")));
    }
    return td;
  }

  const EvalInputs& inputs_;
  InputFlows& flows_;
  const bool isUv_;
  const AtlasLayout atlas_;  // the one the variant is rendered from
  DriftAccumulator drift_;
  cv::Mat prevOut_, prevRef_;
  UvMap prevUv_;
  TexelPixelPositions prevPositions_, curPositions_;  // T-diff's, of frames i - 1 and i
};

// A UV variant's texture: the one given, or (the constant-texture protocol) frame 0's texture
// through these UVs, holes filled, written to `dir`.
cv::Mat variantTexture(const EvalJob& job, const EvalInputs& inputs, WarpKernels& warp, size_t vi,
                       const fs::path& dir) {
  const EvalVariant& v = job.variants[vi];
  if (!v.texture.empty()) return readTexture(v.texture);
  const FrameInput first = loadFrameInput(inputs.frames, 0, inputs.files[vi][0], inputs.masks);
  cv::Mat texture = warp.splat(first.image, first.uv, inputs.atlas, Sampling::Bilinear);
  fillHoles(texture, inputs.atlas);
  writeTexture(dir / "texture.png", texture);
  return texture;
}

// What every run of a variant's frames shares: its folder, and for a UV variant the texture it
// is rendered from.
struct VariantSetup {
  fs::path dir;
  cv::Mat texture;
  RenderParams render;
};

VariantSetup setUpVariant(const EvalJob& job, const EvalInputs& inputs, WarpKernels& warp, size_t vi) {
  const EvalVariant& v = job.variants[vi];
  VariantSetup s;
  s.dir = job.out / v.name;
  makeOutputFolder(s.dir);
  if (!v.iuv.empty()) {
    s.texture = variantTexture(job, inputs, warp, vi, s.dir);
    makeOutputFolder(s.dir / "render");
    s.render = renderFrom(s.texture, v.texture.empty() ? "texture" : v.texture.string());
  }
  return s;
}

// Frames [run.begin, run.end) of a variant: a UV variant's renders written to
// OUT/<variant>/render/, each frame's measures into `run`.
void measureRun(const EvalJob& job, const EvalInputs& inputs, const VariantSetup& setup, WarpKernels& warp,
                InputFlows& flows, FrameRun& run) {
  const auto start = Clock::now();
  const size_t vi = run.variant;
  const bool isUv = !job.variants[vi].iuv.empty();
  VariantMeter meter(job, inputs, flows, isUv, setup.render.atlas);
  auto frame = [&](size_t i, FrameInput& in) {
    cv::Mat out;
    if (isUv) {
      in = loadUvFrame(inputs, vi, i);
      out = renderVariant(warp, in, setup.texture, setup.render);
    } else {
      in = loadRenderedFrame(inputs, vi, i, out);
    }
    return out;
  };
  if (run.begin > 0) {
    FrameInput in;
    const cv::Mat out = frame(run.begin - 1, in);
    meter.prime(in, out);
  }
  for (size_t i = run.begin; i < run.end; ++i) {
    FrameInput in;
    const cv::Mat out = frame(i, in);
    if (isUv) writeImageAtomic(setup.dir / "render" / (inputs.frames.name(i) + ".png"), out);
    run.frames.push_back(meter.add(i, in, out));
  }
  run.drift = meter.drift();
  run.seconds = secondsSince(start);
}

// A variant's means from its runs, in frame order (the sums as one pass over the frames makes
// them), and its frames.csv.
VariantMetrics variantMetrics(const EvalJob& job, const EvalInputs& inputs, const std::vector<FrameRun>& runs,
                              size_t vi) {
  const EvalVariant& v = job.variants[vi];
  const bool isUv = !v.iuv.empty();
  VariantMetrics m;
  m.name = v.name;
  m.frames = inputs.frames.size();
  const double n = double(m.frames);
  double coverage = 0, tdiff = 0, lpips = 0, tlp = 0;
  size_t fgFrames = 0, coverageFrames = 0, tdiffPairs = 0;
  DriftAccumulator drift(DriftOptions{job.tile, job.tile / 10.0});
  std::ostringstream csv;
  csv << "frame,psnr_fg,psnr,ssim,tof,tdiff,coverage\n";
  for (const FrameRun& run : runs) {
    if (run.variant != vi) continue;
    m.seconds += run.seconds;
    drift.add(run.drift);
    for (size_t k = 0; k < run.frames.size(); ++k) {
      const size_t i = run.begin + k;
      const FrameMeasures& f = run.frames[k];
      // Means over frames: a frame rebuilt exactly counts kPsnrCap, one with an empty mask not at all.
      if (!std::isnan(f.psnrForeground)) m.psnrForeground += std::min(f.psnrForeground, kPsnrCap), ++fgFrames;
      m.psnr += std::min(f.psnr, kPsnrCap) / n;
      m.ssim += f.ssim / n;
      if (!std::isnan(f.coverage)) coverage += f.coverage, ++coverageFrames;
      if (inputs.lpips) lpips += f.lpips / n;
      if (i > 0) {
        m.tof += f.tof / (n - 1);
        if (inputs.lpips) tlp += f.tlp / (n - 1);
        if (isUv) tdiff += f.tdiff, ++tdiffPairs;
      }
      csv << inputs.frames.name(i) << ',' << f.psnrForeground << ',' << f.psnr << ',' << f.ssim << ',' << f.tof << ','
          << f.tdiff << ',' << f.coverage << '\n';
    }
  }
  m.psnrForeground = fgFrames ? m.psnrForeground / fgFrames : NAN;
  if (isUv) {
    m.coverage = coverageFrames ? coverage / coverageFrames : NAN;
    if (tdiffPairs) m.tdiff = tdiff / tdiffPairs;
    if (!inputs.gt.empty()) m.drift = drift.stats();
  }
  if (inputs.lpips) {
    m.lpips = lpips;
    m.tlp = tlp;
  }
  writeFileAtomic(job.out / v.name / "frames.csv", csv.str());
  return m;
}

// Input | each UV variant (through the re-texturing atlas, or its own texture) | ..., and the
// middle frame's row as a PNG beside the video.
void writeSideBySideVideo(const EvalJob& job, const EvalInputs& inputs, WarpKernels& warp) {
  const FrameSequence& frames = inputs.frames;
  if (job.video.has_parent_path()) makeOutputFolder(job.video.parent_path());
  SideBySideVideo video(job.video, job.fps);
  for (size_t i = 0; i < frames.size(); ++i) {
    Panels panels{{toBgr8(toFloat4(frames.read(i))), "input " + frames.name(i)}};
    for (size_t vi = 0; vi < job.variants.size(); ++vi) {
      const EvalVariant& v = job.variants[vi];
      if (v.iuv.empty()) continue;
      cv::Mat out;
      if (inputs.retexture.empty()) {  // through its own texture: the render the metrics were taken on
        out = readImage(job.out / v.name / "render" / (frames.name(i) + ".png"));
      } else {
        out = renderVariant(warp, loadUvFrame(inputs, vi, i), inputs.retexture,
                            renderFrom(inputs.retexture, job.retexture.string()));
      }
      panels.emplace_back(out, v.name);
    }
    const cv::Mat row = video.write(panels);
    if (i == frames.size() / 2) writeImageAtomic(job.video.parent_path() / (job.video.stem().string() + ".png"), row);
  }
  video.finish();
  if (!job.quiet) std::fprintf(stderr, "eval: side-by-side video %s\n", job.video.string().c_str());
}
size_t cores() { return std::max(1u, std::thread::hardware_concurrency()); }

// fn(kernels, k) for k in [0, tasks), a thread per core taking the next task, each thread with
// its own kernels on `device`; the first exception stops the others and is rethrown here.
void onEveryCore(Device& device, size_t tasks, const std::function<void(WarpKernels&, size_t)>& fn) {
  std::vector<std::unique_ptr<WarpKernels>> own(cores());
  parallelFor(tasks, cores(), [&](size_t thread, size_t k) {
    if (!own[thread]) own[thread] = std::make_unique<WarpKernels>(device);
    fn(*own[thread], k);
  });
}
}  // namespace

EvalReport runEvalJob(const EvalJob& job) {
  EvalInputs inputs = checkEvalInputs(job);
  makeOutputFolder(job.out);
  const auto devices = openDevices(effectiveDeviceSpec(job.devices));
  EvalReport report;
  report.lpipsAvailable = inputs.lpips != nullptr;
  InputFlows flows(inputs.frames);
  WarpKernels warp(*devices.front());
  std::vector<VariantSetup> setups;
  for (size_t vi = 0; vi < job.variants.size(); ++vi) setups.push_back(setUpVariant(job, inputs, warp, vi));
  // Each variant in as many runs of frames as there are cores, a thread per core taking the next:
  // most of the work is on the host (flows, SSIM, T-diff's texel positions), one core each. Each
  // thread has its own kernels on the first device. A run's frames measure as in one pass (the
  // run is primed with the frame before it) and the means are taken in frame order, so the
  // numbers depend neither on the threads nor on where the runs begin.
  const size_t frames = inputs.frames.size();
  const size_t runLength = (frames + cores() - 1) / cores();
  std::vector<FrameRun> runs;
  for (size_t vi = 0; vi < job.variants.size(); ++vi)
    for (size_t begin = 0; begin < frames; begin += runLength)
      runs.push_back(FrameRun{vi, begin, std::min(frames, begin + runLength), {}, DriftAccumulator(), 0});
  std::vector<std::atomic<size_t>> left(job.variants.size());
  for (const FrameRun& r : runs) ++left[r.variant];
  onEveryCore(*devices.front(), runs.size(), [&](WarpKernels& own, size_t k) {
    measureRun(job, inputs, setups[runs[k].variant], own, flows, runs[k]);
    if (--left[runs[k].variant] == 0 && !job.quiet)
      std::fprintf(stderr, "eval: %s done, %zu frames\n", job.variants[runs[k].variant].name.c_str(), frames);
  });
  for (size_t vi = 0; vi < job.variants.size(); ++vi) report.rows.push_back(variantMetrics(job, inputs, runs, vi));
  if (!job.video.empty()) writeSideBySideVideo(job, inputs, warp);
  return report;
}

}  // namespace tuv
