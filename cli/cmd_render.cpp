// tuv render: IUV sequence + texture atlas -> PNG frames or an MP4.
#include "cli/commands.hpp"
#include "host/io/video_file.hpp"
#include "host/pipeline/render_job.hpp"
#include "host/pipeline/texture_job.hpp"

namespace tuv::cli {

Command addRenderCommand(CLI::App& root) {
  auto* app =
      addCommand(root, "render", "IUV + atlas -> frames or an .mp4 (re-texturing, try-on)",
                 "Render frames from a texture atlas through UV maps (one lookup per pixel): the rebuilt\n"
                 "frames, or a re-textured video when the atlas is another garment or a grid.\n"
                 "--out DIR writes DIR/<frame>.png; --out FILE.mp4 also keeps FILE_frames/ so a rerun resumes.");
  struct Flags {
    RenderJob job;
    ParamTable params;
    std::string sampling = "bilinear", background, keepParts, json, shard = "0/1";
    bool compat = false;
  };
  auto f = std::make_shared<Flags>();
  RenderJob& job = f->job;
  app->add_option("--iuv", job.iuv, "folder (or one file) of IUV maps, DensePose PNG or .npy")->required();
  app->add_option("--texture", job.texture, "the atlas (4N x 6N DensePose, or N x N single chart); alpha 0 = hole")
      ->required();
  app->add_option("--out", job.out, "output folder, an .mp4, or a .png for one frame")->required();
  app->add_option("--frames", job.frames, "the input frames: needed for --background frames and --keep-parts");
  app->add_option("--background", f->background,
                  "what shows where there is no UV: frames, white, black, transparent "
                  "(default: frames with --frames, else black)")
      ->check(CLI::IsMember({"frames", "white", "black", "transparent"}));
  app->add_option("--keep-parts", f->keepParts,
                  "parts taken from each frame's own texture, as try-on keeps face and hands: numbers "
                  "1..24 or names (head, hands, feet, torso, upper-arms, ...), comma separated");
  declareSampling(f->params, f->sampling);
  f->params.add("tile", job.tile, "expected tile size N, checked against the atlas (0: any)", Range::between(0, 2048));
  declareFps(f->params, job.fps);
  addParamFlags(*app, f->params);
  app->add_flag("--compat", f->compat, "the official code's conventions: nearest texel by truncation");
  app->add_option("--json", f->json, "write a summary of the run to this file");
  addDeviceFlags(*app, job.devices);
  addShardFlag(*app, f->shard);
  app->add_option("--masks", job.masks.folder, "folder of masks, for --keep-parts");
  return {app, [f, app] {
            RenderJob& job = f->job;
            job.record = outputRecord(*app);
            job.params.sampling = samplingFrom(f->sampling, f->compat);
            job.params.background = !f->background.empty() ? f->background : job.frames.empty() ? "black" : "frames";
            job.params.keepParts = parsePartList(f->keepParts);
            job.shard = shardOf(*app, f->shard);
            const JobReport report = renderSequence(job);
            if (!f->json.empty()) writeJobJson(f->json, "render", report);
            return 0;
          }};
}

}  // namespace tuv::cli
