// tuv texture: frames + IUV -> texture atlas per frame, or one atlas from a chosen frame.
#include "cli/commands.hpp"
#include "host/core/atlas_params.hpp"
#include "host/pipeline/render_job.hpp"
#include "host/pipeline/texture_job.hpp"

namespace tuv::cli {

Command addTextureCommand(CLI::App& root) {
  auto* app = addCommand(root, "texture", "frames + IUV -> texture atlases (alpha = hole mask)",
                         "Extract texture atlases: splat each frame through its UV map into the atlas (DensePose\n"
                         "layout: 24 tiles of N x N, 6 rows x 4 columns, column-major). Writes 8-bit BGRA PNGs whose\n"
                         "alpha is the hole mask (255 = filled, 0 = hole); outputs are named after the frames.");
  struct Flags {
    TextureJob job;
    ParamTable params;
    std::string sampling = "bilinear", json, shard = "0/1";
    int tile = 200;
    bool compat = false;
  };
  auto f = std::make_shared<Flags>();
  TextureJob& job = f->job;
  app->add_option("--frames", job.frames, "folder of frames (natural order), a video, or one image")->required();
  app->add_option("--iuv", job.iuv, "folder (or one file) of IUV maps, DensePose PNG or .npy, paired by name")
      ->required();
  app->add_option("--out", job.out, "output folder; a .png file with --frame")->required();
  app->add_option("--frame", job.frame, "only this frame (index or name), e.g. the reference texture");
  declareTile(f->params, f->tile);
  declareSampling(f->params, f->sampling);
  f->params.add("fill_holes", job.params.fillHoles,
                "fill the holes between splatted texels (push-pull, inside each tile; alpha 128 marks them), "
                "so that other frames' UVs find colour when rendering from this atlas");
  job.masks.declare(f->params);
  addParamFlags(*app, f->params);
  app->add_flag("--compat", f->compat,
                "the official code's conventions: truncated texel index, last pixel wins, UVs outside the mask kept");
  app->add_option("--json", f->json, "write a summary (outputs, per-frame atlas coverage) to this file");
  addDeviceFlags(*app, job.devices);
  addShardFlag(*app, f->shard);
  return {app, [f, app] {
            TextureJob& job = f->job;
            job.record = outputRecord(*app);
            job.params.atlas = AtlasLayout::densePose(f->tile);
            job.params.sampling = samplingFrom(f->sampling, f->compat);
            job.params.dropOutsideMask = !f->compat;
            job.shard = shardOf(*app, f->shard);
            const JobReport report = runTextureJob(job);
            if (!f->json.empty()) writeJobJson(f->json, "texture", report);
            return 0;
          }};
}

}  // namespace tuv::cli
