#include "host/pipeline/tryon_job.hpp"

#include "host/core/errors.hpp"
#include "host/texture/texture.hpp"

namespace tuv {

TryonReport runTryon(const TryonJob& job) {
  checkDeviceSpec(job.devices);
  const std::vector<int> keep = parsePartList(job.keepParts);
  if (!keep.empty() && job.frames.empty()) throw UsageError("--keep-parts takes the parts from --frames: give them");
  if (job.out.empty()) throw UsageError("tryon: give --out (a video or a folder)");
  // A missing, unreadable or wrong atlas is refused before the long part (and before P^g is made).
  AtlasLayout::fromAtlasSize(readTexture(job.texture).size(), job.texture.string());
  TryonReport report;
  const fs::path base = job.out.has_extension() ? job.out.parent_path() / job.out.stem() : job.out;
  report.uv = base.string() + "_uv";
  // P^g and a video's frames go beside --out: they must not overwrite an input either.
  refuseOutputsOverInputs({{"--out's P^g folder", report.uv}, {"--out's frames folder", base.string() + "_frames"}},
                          {{"--iuv", job.infer.iuv},
                           {"--model", job.infer.model},
                           {"--frames", job.frames},
                           {"--masks", job.masks.folder},
                           {"--texture", job.texture}});

  const std::string silhouette = !job.silhouette.empty() ? job.silhouette : job.frames.empty() ? "generated" : "frames";
  if (silhouette == "frames" && job.frames.empty())
    throw UsageError("--silhouette frames takes the person's outline from --frames: give them");
  if (job.frames.empty() && !job.masks.folder.empty())
    throw UsageError("--masks are the masks of --frames: give --frames too");
  InferJob infer = job.infer;
  static_cast<SequenceJob&>(infer) = job;  // devices, shard, quiet
  if (silhouette == "frames") {
    infer.frames = job.frames;
    infer.masks = job.masks;
  }
  infer.out = report.uv;
  report.infer = runInferJob(infer);

  RenderJob render;
  render.iuv = report.uv;
  render.texture = job.texture;
  render.out = job.out;
  render.frames = job.frames;
  render.keepIuv = job.infer.iuv;  // the driving video's own head and hands are kept too
  render.masks = job.masks;
  render.params.background = !job.background.empty() ? job.background : job.frames.empty() ? "black" : "frames";
  render.params.keepParts = keep;
  render.fps = job.fps;
  static_cast<SequenceJob&>(render) = job;
  report.render = renderSequence(render);
  return report;
}

}  // namespace tuv
