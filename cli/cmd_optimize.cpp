// tuv optimize: UV optimization (P^o) on the devices (host/pipeline/optimize_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/pipeline/optimize_job.hpp"

namespace tuv::cli {

Command addOptimizeCommand(CLI::App& root) {
  auto* app =
      addCommand(root, "optimize", "UVs that rebuild each frame from its own texture (P^o, OpenCL)",
                 "UV optimization (paper 4.2, P^o): move each pixel's UV inside its tile to minimise\n"
                 "  255^2 mean (I - T_P(P))^2 + alpha1 mean |grad P|^2 + alpha2 mean |Hessian P|^2\n"
                 "where T_P is the frame splatted through P itself (so P is found that rebuilds the frame from\n"
                 "its own texture with smooth UVs). Gradient through both the lookup and the texture, on the\n"
                 "OpenCL devices, frames split across them. Writes OUT/<frame>.npy and OUT/loss/<frame>.csv.");
  struct Flags {
    OptimizeJob job;
    ParamTable params;
    std::string json, shard = "0/1";
  };
  auto f = std::make_shared<Flags>();
  OptimizeJob& job = f->job;
  app->add_option("--frames", job.frames, "folder of frames (natural order), a video, or one image")->required();
  app->add_option("--iuv", job.iuv, "folder (or one file) of IUV maps to optimise, usually `tuv extend` output")
      ->required();
  app->add_option("--out", job.out, "output folder")->required();
  declareJobFlags(f->params, job, job.tile);
  addParamFlags(*app, f->params);
  app->add_flag("--png", job.png, "also write DensePose PNGs (OUT/png/<frame>_IUV.png)");
  app->add_flag("--plot", job.plot, "also draw each frame's loss curve (OUT/loss/<frame>.png)");
  app->add_option("--json", f->json, "write a summary (loss before/after, steps, time per frame)");
  addDeviceFlags(*app, job.devices);
  addShardFlag(*app, f->shard);
  return {app, [f, app] {
            f->job.shard = shardOf(*app, f->shard);
            f->job.record = outputRecord(*app);
            const OptimizeReport r = runOptimizeJob(f->job);
            double before = 0, after = 0;
            for (const auto& [name, s] : r.stats) before += s.lossBefore, after += s.lossAfter;
            if (!r.stats.empty())
              std::printf("optimize: %zu frame(s), mean loss %.2f -> %.2f\n", r.stats.size(), before / r.stats.size(),
                          after / r.stats.size());
            if (!f->json.empty()) writeOptimizeJson(f->json, r);
            return 0;
          }};
}

}  // namespace tuv::cli
