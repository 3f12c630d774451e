#include "host/pipeline/eval_job.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/core/files.hpp"
#include "host/io/flow_io.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/viz/panels.hpp"
#include "host/io/frame_input.hpp"
#include "host/texture/render.hpp"
#include "host/texture/texture.hpp"

namespace tuv {

namespace {
std::pair<std::string, std::string> splitSpec(const std::string& spec, const std::string& flag) {
  const size_t eq = spec.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size())
    throw UsageError(flag + " " + spec + ": expected NAME=PATH");
  const std::string name = spec.substr(0, eq);
  if (name.find_first_of("/\\ ") != std::string::npos)
    throw UsageError(flag + " " + spec + ": a variant name is one word (it names a folder)");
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

std::string fmt(double v, const char* f) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}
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

struct LpipsModel::Impl {
  cv::dnn::Net net;
  std::string file;
};

LpipsModel::LpipsModel(const fs::path& file) : impl_(new Impl) {
  impl_->file = file.string();
  try {
    impl_->net = cv::dnn::readNetFromONNX(file.string());
  } catch (const cv::Exception& e) {
    delete impl_;
    throw InputError(file.string(), "not an ONNX model OpenCV can load: " + std::string(e.err));
  }
}
LpipsModel::~LpipsModel() { delete impl_; }

double LpipsModel::distance(const cv::Mat& a8, const cv::Mat& b8) {
  // RGB in [-1, 1], as the lpips package expects; inputs named in0 and in1 (see the README).
  auto blob = [](const cv::Mat& m) { return cv::dnn::blobFromImage(m, 1.0 / 127.5, {}, cv::Scalar::all(127.5), true); };
  impl_->net.setInput(blob(a8), "in0");
  impl_->net.setInput(blob(b8), "in1");
  const double d = cv::mean(impl_->net.forward())[0];
  if (!std::isfinite(d))
    throw InputError(impl_->file, "the model gave " + std::to_string(d) +
                                      " (OpenCV's ONNX importer mis-runs some reductions: see the README's export recipe)");
  return d;
}

EvalReport runEvalJob(const EvalJob& job) {
  if (job.variants.empty()) throw UsageError("nothing to evaluate: give --uv NAME=DIR and/or --renders NAME=DIR");
  for (size_t a = 0; a < job.variants.size(); ++a)
    for (size_t b = a + 1; b < job.variants.size(); ++b)
      if (job.variants[a].name == job.variants[b].name)
        throw UsageError("two variants are named " + job.variants[a].name);
  const FrameSequence frames = FrameSequence::open(job.frames);
  const AtlasLayout atlas = AtlasLayout::densePose(job.tile);
  // Ground truth for drift: an explicit synth folder, or the one --frames sits in.
  fs::path gt = job.groundTruth;
  if (gt.empty() && fs::exists(job.frames.parent_path() / "gt" / "flow")) gt = job.frames.parent_path();
  if (!gt.empty() && !fs::exists(gt / "gt" / "flow"))
    throw InputError(gt.string(), "no gt/flow folder: not a `tuv synth` output");
  // Check every input before any work.
  std::vector<std::vector<fs::path>> inputs;
  for (const auto& v : job.variants) {
    if (!v.iuv.empty()) {
      inputs.push_back(pairIuvFiles(frames.names(), v.iuv));
      if (!v.texture.empty()) readTexture(v.texture);
    } else {
      const FrameSequence renders = FrameSequence::open(v.renders);
      std::vector<fs::path> files;
      for (const auto& name : frames.names()) {
        size_t k = 0;
        while (k < renders.size() && renders.name(k) != name) ++k;
        if (k == renders.size()) throw InputError(v.renders.string(), "no rendered frame named " + name);
        files.push_back(renders.source(k));
      }
      inputs.push_back(files);
    }
  }
  std::unique_ptr<LpipsModel> lpips;
  if (!job.lpips.empty()) lpips = std::make_unique<LpipsModel>(job.lpips);
  const cv::Mat retexture = job.retexture.empty() ? cv::Mat() : readTexture(job.retexture);
  if (!job.video.empty() && lowerExtension(job.video) != ".mp4" && lowerExtension(job.video) != ".avi")
    throw UsageError("--video " + job.video.string() + ": give an .mp4 or .avi file");
  makeOutputFolder(job.out);

  const auto devices = openDevices(effectiveDeviceSpec(job.devices));
  WarpKernels warp(*devices.front());
  EvalReport report;
  report.lpipsAvailable = lpips != nullptr;
  // tOF's flows between consecutive input frames, the same for every variant: kept after the
  // first variant unless they would take over 1 GiB (a long high-resolution sequence).
  std::vector<cv::Mat> inputFlows(frames.size());
  const cv::Size frameSize = frames.read(0).size();
  const bool keepInputFlows = double(frames.size()) * frameSize.area() * 8 <= double(1 << 30);
  for (size_t vi = 0; vi < job.variants.size(); ++vi) {
    const EvalVariant& v = job.variants[vi];
    const auto start = std::chrono::steady_clock::now();
    const bool isUv = !v.iuv.empty();
    const fs::path dir = job.out / v.name;
    makeOutputFolder(dir);
    cv::Mat texture;
    if (isUv) {
      if (!v.texture.empty()) {
        texture = readTexture(v.texture);
      } else {
        // The constant-texture protocol: frame 0's texture through these UVs, holes filled.
        const FrameInput first = loadFrameInput(frames, 0, inputs[vi][0], job.masks);
        texture = warp.splat(first.image, first.uv, atlas, Sampling::Bilinear);
        fillHoles(texture, atlas);
        writeTexture(dir / "texture.png", texture);
      }
      makeOutputFolder(dir / "render");
    }
    RenderParams render;
    if (isUv) render.atlas = AtlasLayout::fromAtlasSize(texture.size(), v.texture.empty() ? "texture" : v.texture.string());
    render.background = "frames";
    VariantMetrics m;
    m.name = v.name;
    m.frames = frames.size();
    double coverage = 0, tdiff = 0, lp = 0, tlp = 0;
    size_t fgFrames = 0;
    size_t tdiffPairs = 0;
    // Drift in texels of a --tile tile (UV units, whatever atlas a variant is rendered from),
    // the part-change penalty a tenth of it.
    DriftAccumulator drift(DriftOptions{job.tile, job.tile / 10.0});
    std::ostringstream csv;
    csv << "frame,psnr_fg,psnr,ssim,tof,tdiff,coverage\n";
    cv::Mat prevOut, prevRef;
    UvMap prevUv;
    TexelPositions prevPositions, curPositions;  // T-diff's, of frames i - 1 and i
    for (size_t i = 0; i < frames.size(); ++i) {
      FrameInput in;
      cv::Mat out;
      if (isUv) {
        in = loadFrameInput(frames, i, inputs[vi][i], job.masks, false);
        in.uv.keepInside(in.mask);
        out = renderVariant(warp, in, texture, render);
        writeImageAtomic(dir / "render" / (frames.name(i) + ".png"), out);
      } else {
        const cv::Mat image8 = frames.read(i);
        in.image = toFloat4(image8);
        in.mask = computeMask(image8, frames.name(i), frames.source(i), job.masks);
        out = readImage(inputs[vi][i]);
        if (out.size() != image8.size())
          throw InputError(inputs[vi][i].string(), "is " + std::to_string(out.cols) + "x" + std::to_string(out.rows) +
                                                       " but its frame " + frames.source(i) + " is " +
                                                       std::to_string(image8.cols) + "x" + std::to_string(image8.rows));
        if (out.channels() == 4) cv::cvtColor(out, out, cv::COLOR_BGRA2BGR);
      }
      const cv::Mat ref = toBgr8(in.image);
      const double pf = foregroundPsnr(out, ref, in.mask);
      const double pa = foregroundPsnr(out, ref, cv::Mat(ref.size(), CV_8UC1, cv::Scalar(255)));
      const double s = ssim(out, ref);
      // Means over frames: a frame rebuilt exactly counts kPsnrCap, one with an empty mask not at all.
      if (!std::isnan(pf)) m.psnrForeground += std::min(pf, kPsnrCap), ++fgFrames;
      m.psnr += std::min(pa, kPsnrCap) / frames.size();
      m.ssim += s / frames.size();
      double tof = NAN, td = NAN, cov = NAN;
      if (isUv) {
        cov = cv::countNonZero((in.uv.part > 0) & in.mask) / double(std::max(1, cv::countNonZero(in.mask)));
        coverage += cov / frames.size();
      }
      if (lpips) {
        const double dOut = lpips->distance(out, ref);
        lp += dOut / frames.size();
        if (i > 0) {
          tlp += std::abs(lpips->distance(prevOut, out) - lpips->distance(prevRef, ref)) / (frames.size() - 1);
        }
      }
      if (i > 0) {
        cv::Mat inputFlow = inputFlows[i].empty() ? tofFlow(prevRef, ref) : inputFlows[i];
        if (keepInputFlows) inputFlows[i] = inputFlow;
        tof = flowDistance(tofFlow(prevOut, out), inputFlow);
        m.tof += tof / (frames.size() - 1);
        if (isUv) {
          curPositions = texelPositionsOf(warp, in.uv, render.atlas);
          td = temporalDifference(warp, prevPositions, curPositions, in.uv, prevOut, out, render.atlas).mean;
          tdiff += td;
          ++tdiffPairs;
          if (!gt.empty()) {
            const std::string flowName = frames.name(i - 1);
            drift.add(prevUv, in.uv, readFlow(gt / "gt" / "flow" / (flowName + ".flo")),
                      readImage(gt / "gt" / "occlusion" / (flowName + ".png")));
          }
        }
      }
      csv << frames.name(i) << ',' << pf << ',' << pa << ',' << s << ',' << tof << ',' << td << ',' << cov << '\n';
      if (isUv && i == 0) curPositions = texelPositionsOf(warp, in.uv, render.atlas);
      prevOut = out;
      prevRef = ref;
      prevUv = in.uv;
      prevPositions = curPositions;
    }
    m.psnrForeground = fgFrames ? m.psnrForeground / fgFrames : NAN;
    if (isUv) {
      m.coverage = coverage;
      if (tdiffPairs) m.tdiff = tdiff / tdiffPairs;
      if (!gt.empty()) m.drift = drift.stats();
    }
    if (lpips) {
      m.lpips = lp;
      m.tlp = tlp;
    }
    writeFileAtomic(dir / "frames.csv", csv.str());
    m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!job.quiet)
      std::fprintf(stderr, "eval: %s, %zu frames in %.1fs\n", v.name.c_str(), frames.size(), m.seconds);
    report.rows.push_back(m);
  }
  if (!job.video.empty()) {
    // Input | each UV variant (through the re-texturing atlas, or its own texture) | ...
    if (job.video.has_parent_path()) makeOutputFolder(job.video.parent_path());
    SideBySideVideo video(job.video, job.fps);
    for (size_t i = 0; i < frames.size(); ++i) {
      const cv::Mat image8 = frames.read(i);
      Panels panels{{toBgr8(toFloat4(image8)), "input " + frames.name(i)}};
      for (size_t vi = 0; vi < job.variants.size(); ++vi) {
        if (job.variants[vi].iuv.empty()) continue;
        const EvalVariant& v = job.variants[vi];
        cv::Mat out;
        if (retexture.empty()) {  // through its own texture: the render the metrics were taken on
          out = readImage(job.out / v.name / "render" / (frames.name(i) + ".png"));
        } else {
          FrameInput in = loadFrameInput(frames, i, inputs[vi][i], job.masks, false);
          in.uv.keepInside(in.mask);
          RenderParams render;
          render.atlas = AtlasLayout::fromAtlasSize(retexture.size(), job.retexture.string());
          render.background = "frames";
          out = renderVariant(warp, in, retexture, render);
        }
        panels.emplace_back(out, v.name);
      }
      const cv::Mat row = video.write(panels);
      if (i == frames.size() / 2) {
        writeImageAtomic(job.video.parent_path() / (job.video.stem().string() + ".png"), row);
      }
    }
    video.finish();
    if (!job.quiet) std::fprintf(stderr, "eval: side-by-side video %s\n", job.video.string().c_str());
  }
  return report;
}

std::string evalMarkdown(const EvalReport& r) {
  std::ostringstream s;
  s << "| variant | coverage | PSNR fg (dB) | PSNR (dB) | SSIM | LPIPS | tOF (px) | tLP | T-diff | drift (texels) |\n"
    << "|---|---|---|---|---|---|---|---|---|---|\n";
  const std::string na = r.lpipsAvailable ? "-" : "unavailable";
  for (const auto& m : r.rows) {
    s << "| " << m.name << " | " << (m.coverage ? fmt(100 * *m.coverage, "%.1f %%") : "-") << " | "
      << fmt(m.psnrForeground, "%.2f") << " | " << fmt(m.psnr, "%.2f") << " | " << fmt(m.ssim, "%.4f") << " | "
      << (m.lpips ? fmt(*m.lpips, "%.4f") : na) << " | " << fmt(m.tof, "%.4f") << " | "
      << (m.tlp ? fmt(*m.tlp, "%.4f") : na) << " | " << (m.tdiff ? fmt(*m.tdiff, "%.3f") : "-") << " | "
      << (m.drift ? fmt(m.drift->mean, "%.3f") : "-") << " |\n";
  }
  return s.str();
}

void writeEvalOutputs(const fs::path& out, const EvalReport& r) {
  writeFileAtomic(out / "eval.md", evalMarkdown(r) +
                                       "\nPSNR: mean over frames, an exact frame counted as 100 dB. T-diff: mean per "
                                       "foreground pixel (whose texel both frames saw) of the L1 (B+G+R, 0..255) "
                                       "difference between a frame and its neighbour warped by the motion the UV maps "
                                       "give. drift: texel drift against the true flow, in texels of a --tile tile "
                                       "(tuv synth only). UV variants show the input frame outside the mask.\n" +
                                       (r.lpipsAvailable ? "" : "LPIPS, tLP: no LPIPS model given (--lpips model.onnx).\n"));
  nlohmann::json rows = nlohmann::json::array();
  std::ostringstream csv;
  csv << "variant,frames,coverage,psnr_fg,psnr,ssim,lpips,tof,tlp,tdiff,drift_mean,drift_p95,seconds\n";
  auto opt = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
  auto optCsv = [](const std::optional<double>& v) { return v ? std::to_string(*v) : std::string(); };
  for (const auto& m : r.rows) {
    rows.push_back({{"variant", m.name},
                    {"frames", m.frames},
                    {"coverage", opt(m.coverage)},
                    {"psnr_fg", m.psnrForeground},
                    {"psnr", m.psnr},
                    {"ssim", m.ssim},
                    {"lpips", opt(m.lpips)},
                    {"tof", m.tof},
                    {"tlp", opt(m.tlp)},
                    {"tdiff", opt(m.tdiff)},
                    {"drift_mean", m.drift ? nlohmann::json(m.drift->mean) : nlohmann::json(nullptr)},
                    {"drift_p95", m.drift ? nlohmann::json(m.drift->p95) : nlohmann::json(nullptr)},
                    {"seconds", m.seconds}});
    csv << m.name << ',' << m.frames << ',' << optCsv(m.coverage) << ',' << m.psnrForeground << ',' << m.psnr << ','
        << m.ssim << ',' << optCsv(m.lpips) << ',' << m.tof << ',' << optCsv(m.tlp) << ',' << optCsv(m.tdiff) << ','
        << (m.drift ? std::to_string(m.drift->mean) : "") << ',' << (m.drift ? std::to_string(m.drift->p95) : "")
        << ',' << m.seconds << '\n';
  }
  writeFileAtomic(out / "eval.json",
                  nlohmann::json{{"command", "eval"}, {"lpips_available", r.lpipsAvailable}, {"variants", rows}}.dump(2) +
                      "\n");
  writeFileAtomic(out / "eval.csv", csv.str());
}

}  // namespace tuv
