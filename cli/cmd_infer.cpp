// tuv infer: P^g from raw IUV alone with a trained generator (host/pipeline/infer_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/pipeline/infer_job.hpp"

namespace tuv::cli {

Command addInferCommand(CLI::App& root) {
  auto* app = addCommand(root, "infer", "P^g: coherent UVs for any frames from their raw IUV, with a trained model",
                         "Runs the generator `tuv train` made (MODEL/generator.safetensors) on every raw IUV\n"
                         "map of --iuv (DensePose PNGs or .npy): the whole frame, every pixel, at the scale it\n"
                         "learnt (--every), in tiles when a frame is large. Frames are spread over the devices\n"
                         "(--shard for several processes). With --frames, each frame's person mask is the\n"
                         "silhouette. Writes OUT/<frame>.npy; render it with\n"
                         "  tuv render --iuv OUT --texture MODEL_RUN/relocate/texture/texture.png --out video.mp4");
  struct Flags {
    InferJob job;
    ParamTable params;
    std::string shard = "0/1";
  };
  auto f = std::make_shared<Flags>();
  InferJob& job = f->job;
  app->add_option("--model", job.model, "a `tuv train` model folder")->required();
  app->add_option("--iuv", job.iuv, "folder (or one file) of raw IUV maps")->required();
  app->add_option("--out", job.out, "output folder")->required();
  app->add_option("--frames", job.frames,
                  "the frames of --iuv: the person's mask (--masks, --background) then bounds P^g, every pixel in\n"
                  "it gets a body part and none outside; without, G's own part map is the silhouette");
  job.masks.declare(f->params);
  job.declare(f->params);
  addParamFlags(*app, f->params);
  app->add_flag("--png", job.png, "also write DensePose PNGs (OUT/png/<frame>_IUV.png)");
  addDeviceFlags(*app, job.devices);
  addShardFlag(*app, f->shard);
  return {app, [f, app] {
            f->job.shard = shardOf(*app, f->shard);
            f->job.record = outputRecord(*app);
            const JobReport r = runInferJob(f->job);
            std::printf("infer: %zu frame(s) in %s\n", r.frames, f->job.out.string().c_str());
            return 0;
          }};
}

}  // namespace tuv::cli
