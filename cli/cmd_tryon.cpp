// tuv tryon: a trained model's garment in new poses, with any atlas (host/pipeline/tryon_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/io/video_file.hpp"
#include "host/pipeline/tryon_job.hpp"

namespace tuv::cli {

Command addTryonCommand(CLI::App& root) {
  auto* app = addCommand(
      root, "tryon", "virtual try-on: the trained garment in the poses of any raw IUV, with any atlas",
      "Runs the generator `tuv train` made on every raw IUV map of --iuv (poses from any video, or\n"
      "`tuv synth`'s) and renders --texture through the generated UVs: T_o re-renders the learnt\n"
      "garment and person, a new pattern in T_o's layout dresses them in it (a grid:\n"
      "RUN/render/grid_atlas.png). With --frames (the driving video) the person's silhouette in them\n"
      "(--masks, or found as `tuv infer` finds it) bounds G's output, so the garment follows the\n"
      "driving person's outline (--silhouette generated: G's own part map instead), --keep-parts keeps\n"
      "the head and hands from them, and the frames show behind; without, the generated part map is the mask.\n"
      "Writes --out (an .mp4 with OUT_frames/ beside it, or a folder of PNGs) and OUT_uv/ (P^g).\n"
      "Example: tuv tryon --model model --iuv other/iuv --frames other/frames --texture\n"
      "         run/relocate/texture/texture.png --keep-parts head,hands --out tryon.mp4");
  struct Flags {
    TryonJob job;
    ParamTable params;
    std::string shard = "0/1";
  };
  auto f = std::make_shared<Flags>();
  TryonJob& job = f->job;
  app->add_option("--model", job.infer.model, "a `tuv train` model folder")->required();
  app->add_option("--iuv", job.infer.iuv, "the poses: a folder (or one file) of raw IUV maps")->required();
  app->add_option("--texture", job.texture, "the atlas: T_o (RUN/relocate/texture/texture.png) or a pattern")
      ->required();
  app->add_option("--out", job.out, "an .mp4, or a folder of PNG frames")->required();
  app->add_option("--frames", job.frames, "the driving video's frames: the background and --keep-parts");
  app->add_option("--keep-parts", job.keepParts,
                  "parts taken from --frames (head, hands, feet, torso, upper-arms, ... or 1..24), comma separated;\n"
                  "where P^g or the raw IUV has them, and the hair within a head height of the raw head");
  app->add_option("--background", job.background, "frames, white, black or transparent (default: frames with --frames)")
      ->check(CLI::IsMember({"frames", "white", "black", "transparent"}));
  app->add_option("--masks", job.masks.folder, "masks of --frames: the silhouette and --keep-parts");
  app->add_option("--silhouette", job.silhouette,
                  "frames (the person's outline in --frames; the default with them) or generated (G's part map)")
      ->check(CLI::IsMember({"frames", "generated"}));
  job.infer.declare(f->params);
  declareFps(f->params, job.fps);
  addParamFlags(*app, f->params);
  addDeviceFlags(*app, job.devices);
  addShardFlag(*app, f->shard);
  return {app, [f, app] {
            f->job.shard = shardOf(*app, f->shard);
            f->job.record = outputRecord(*app);  // a rerun with other flags must not keep the old P^g
            const TryonReport r = runTryon(f->job);
            std::printf("tryon: %zu frame(s): %s (P^g in %s)\n", r.render.frames, f->job.out.string().c_str(),
                        r.uv.string().c_str());
            return 0;
          }};
}

}  // namespace tuv::cli
