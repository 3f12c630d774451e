#include "host/pipeline/render_job.hpp"

#include <map>
#include <mutex>
#include <optional>

#include <opencv2/imgcodecs.hpp>

#include "host/core/errors.hpp"
#include "host/io/finished_outputs.hpp"
#include "host/io/iuv_io.hpp"
#include "host/io/video_file.hpp"
#include "host/masks/clip_masks.hpp"
#include "host/texture/texture.hpp"

namespace tuv {

namespace {
// Frames, when given, pair with the IUV files by name: IUV file k renders over frame frameOf[k].
std::optional<FrameSequence> pairFrames(const RenderJob& job, const RenderParams& params,
                                        const std::vector<fs::path>& iuvFiles, const std::vector<std::string>& names,
                                        std::vector<size_t>& frameOf) {
  if (job.frames.empty()) {
    if (params.background == "frames" || !params.keepParts.empty())
      throw UsageError(!params.keepParts.empty() ? "--keep-parts needs --frames"
                                                 : "--background frames needs --frames");
    return std::nullopt;
  }
  FrameSequence frames = FrameSequence::open(job.frames);
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < frames.size(); ++i) index[frames.name(i)] = i;
  for (size_t k = 0; k < names.size(); ++k) {
    auto it = index.find(names[k]);
    if (it == index.end())
      throw InputError(job.frames.string(), "no frame named " + names[k] + " (for " + iuvFiles[k].string() + ")");
    frameOf[k] = it->second;
  }
  return frames;
}

// A UV map with parts the atlas has no tile for is bad input (a single-chart atlas for DensePose
// UVs), named here with both files; the warp's own check (a device-side bound) names neither.
void checkAtlasFits(const UvMap& uv, const AtlasLayout& atlas, const fs::path& iuvFile, const fs::path& texture) {
  if (uv.maxPart() > atlas.parts())
    throw InputError(iuvFile.string(), "has part " + std::to_string(uv.maxPart()) + " but " + texture.string() +
                                           " is an atlas of " + std::to_string(atlas.parts()) + " tile(s)");
}

// The frames still to render. The flags that made a folder's frames are kept beside them: other
// flags (another --texture) are refused rather than the old frames taken for done. One .png
// file is always redone.
std::vector<size_t> framesToRender(const RenderJob& job, bool single, const fs::path& folder,
                                   const std::vector<size_t>& selected, const std::vector<fs::path>& outputs,
                                   FileLock& writing) {
  if (single) return selected;
  writing = claimOutputFolder(folder, job.record);
  return pendingOf(selected, outputs);
}

// The job's render parameters with the atlas layout of `texture`, checked against --tile.
RenderParams paramsWithAtlas(const RenderJob& job, const cv::Mat& texture) {
  RenderParams params = job.params;
  params.atlas = AtlasLayout::fromAtlasSize(texture.size(), job.texture.string());
  if (job.tile != 0 && job.tile != params.atlas.tile)
    throw InputError(job.texture.string(), "atlas tile size is " + std::to_string(params.atlas.tile) +
                                               ", --tile says " + std::to_string(job.tile));
  return params;
}

// Where the rendered PNG frames go. A video is encoded from PNG frames kept beside it, so a
// rerun resumes where it stopped; one .png goes where --out says.
fs::path framesFolder(const fs::path& out, bool video, bool single) {
  if (video) return out.parent_path() / (out.stem().string() + "_frames");
  if (single) return out.has_parent_path() ? out.parent_path() : fs::path(".");
  return out;
}

// RenderJob::keepIuv's file for each IUV file, paired by frame name; none without kept parts.
std::vector<fs::path> keepIuvFiles(const RenderJob& job, const RenderParams& params, bool withFrames,
                                   const std::vector<std::string>& names) {
  if (!withFrames || job.keepIuv.empty() || params.keepParts.empty()) return {};
  return pairIuvFiles(names, job.keepIuv);
}

// The pixels the driving raw IUV (`keepFile`) keeps, with the hair of its head, show the frame
// as it is (drivingKeptPixels).
void keepDrivingParts(cv::Mat& out, const FrameInput& in, const UvMap& uv, const fs::path& keepFile,
                      const fs::path& iuvFile, const std::vector<int>& keep) {
  const UvMap driving = readIuv(keepFile);
  if (driving.size() != in.image.size()) throw InputError(keepFile.string(), "is not the size of " + iuvFile.string());
  // copyTo would silently reallocate a rendering of another type or size, losing it.
  if (out.type() != in.image.type() || out.size() != in.image.size())
    throw Error("render: the rendering and frame " + in.name + " differ in type or size");
  in.image.copyTo(out, drivingKeptPixels(driving.part, uv.part, keep));
}

// The video, encoded from the rendered PNG frames.
void encodeVideo(const RenderJob& job, const std::vector<fs::path>& frames) {
  if (job.shard.count != 1)
    throw UsageError("an .mp4 output needs every frame: render shards into a folder, then the video");
  VideoFile video(job.out, job.fps);
  for (const auto& f : frames) {
    cv::Mat img = cv::imread(f.string());
    if (img.empty()) throw InputError(f.string(), "cannot read rendered frame");
    video.write(img);
  }
  video.finish();
}
}  // namespace

JobReport renderSequence(const RenderJob& job) {
  checkDeviceSpec(job.devices);
  const cv::Mat texture = readTexture(job.texture);
  const RenderParams params = paramsWithAtlas(job, texture);
  const std::vector<fs::path> iuvFiles = listIuvFiles(job.iuv);
  std::vector<std::string> names;
  for (const auto& f : iuvFiles) names.push_back(frameKey(f));

  std::vector<size_t> frameOf(iuvFiles.size(), 0);
  const std::optional<FrameSequence> frames = pairFrames(job, params, iuvFiles, names, frameOf);
  const MaskOptions masks = frames ? withClipMasks(job.masks, *frames, job.iuv, job.quiet) : job.masks;
  const std::vector<fs::path> keepFiles = keepIuvFiles(job, params, frames.has_value(), names);
  // Measured: 31 bytes per atlas texel and 57 per frame pixel.
  constexpr WorkerMemory kPerWorker{36, 64};
  requireFrameMemory("render", params.atlas, readIuv(iuvFiles.front()).size(), kPerWorker,
                     job.shard.select(iuvFiles.size()).size(), selectedDevices(job.devices));

  const std::string ext = lowerExtension(job.out);
  const bool video = ext == ".mp4" || ext == ".avi";
  const bool single = ext == ".png";
  if (single && iuvFiles.size() != 1)
    throw UsageError("--out " + job.out.string() + ": one file for " + std::to_string(iuvFiles.size()) +
                     " frames; give a folder or an .mp4");
  const fs::path folder = framesFolder(job.out, video, single);
  makeOutputFolder(folder);
  std::vector<fs::path> outputs;
  for (const auto& n : names) outputs.push_back(single ? job.out : folder / (n + ".png"));

  const std::vector<size_t> selected = job.shard.select(iuvFiles.size());
  FileLock writing;
  const std::vector<size_t> pending = framesToRender(job, single, folder, selected, outputs, writing);
  JobReport report;
  report.frames = selected.size();
  const bool alpha = params.background == "transparent";
  auto process = [&](WarpKernels& warp, size_t k) {
    // The UVs are rendered as given (not cut to the mask); the frame only serves the
    // background and --keep-parts.
    std::optional<FrameInput> in;
    if (frames) in = loadFrameInput(*frames, frameOf[k], iuvFiles[k], masks, false);
    const UvMap uv = in ? in->uv : readIuv(iuvFiles[k]);
    checkAtlasFits(uv, params.atlas, iuvFiles[k], job.texture);
    cv::Mat out = renderFrame(warp, uv, texture, params, in ? &*in : nullptr);
    if (!keepFiles.empty()) keepDrivingParts(out, *in, uv, keepFiles[k], iuvFiles[k], params.keepParts);
    writeImageAtomic(outputs[k], alpha ? toBgra8(out) : toBgr8(out));
    if (!single) FinishedOutputs::record(folder, outputs[k]);
  };
  report.run = runOnDevices("render", job.devices, job.quiet, pending, selected.size() - pending.size(),
                            workersWith<WarpKernels>(process));
  for (size_t k : selected) report.outputs.push_back(outputs[k]);

  if (video) {
    encodeVideo(job, outputs);
    report.video = job.out;
  }
  return report;
}

}  // namespace tuv
