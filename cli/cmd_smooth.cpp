// tuv smooth: the trivial temporal baseline of the raw IUV, for tuv eval to set beside P^g
// (host/pipeline/smooth_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/pipeline/smooth_job.hpp"

namespace tuv::cli {

Command addSmoothCommand(CLI::App& root) {
  auto* app = addCommand(
      root, "smooth", "raw IUV -> each pixel's U, V averaged over its neighbouring frames (the trivial baseline)",
      "Writes OUT/<frame>.npy: each frame's raw IUV with every covered pixel's U, V the mean over the\n"
      "frames t - R .. t + R (clipped at the ends) where the raw part at that pixel is frame t's. No\n"
      "training: the baseline a generator with temporal context (tuv train --context) must beat. Compare\n"
      "with tuv eval --uv smoothed=OUT,ATLAS beside the raw IUV and P^g.");
  struct Flags {
    SmoothJob job;
    ParamTable params;
    std::string shard = "0/1";
  };
  auto f = std::make_shared<Flags>();
  SmoothJob& job = f->job;
  app->add_option("--iuv", job.iuv, "folder of raw IUV maps (DensePose PNG or .npy), natural order")->required();
  app->add_option("--out", job.out, "output folder")->required();
  job.declare(f->params);
  addParamFlags(*app, f->params);
  addShardFlag(*app, f->shard);
  app->add_flag("--quiet", job.quiet, "no progress");
  return {app, [f, app] {
            f->job.shard = shardOf(*app, f->shard);
            f->job.record = outputRecord(*app);
            const SmoothReport r = runSmoothJob(f->job);
            std::printf("smooth: %zu frame(s), %zu made, %zu already there (radius %d) in %.1fs -> %s\n", r.frames,
                        r.made, r.frames - r.made, f->job.radius, r.seconds, f->job.out.string().c_str());
            return 0;
          }};
}

}  // namespace tuv::cli
