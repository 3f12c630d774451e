// tuv extend: raw UVs -> UVs covering the whole silhouette (host/pipeline/extend_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/pipeline/extend_job.hpp"

namespace tuv::cli {

namespace {
void printSummary(const ExtendReport& r) {
  double before = 0, after = 0, iters = 0;
  size_t points = 0;
  for (const auto& [name, s] : r.stats) {
    before += s.coverageBefore;
    after += s.coverageAfter;
    iters += s.meanIterations * s.pointsAdded;
    points += s.pointsAdded;
  }
  if (!r.stats.empty())
    std::printf(
        "extend: %zu frame(s): coverage of the mask %.1f %% -> %.1f %%, %zu points added, %.1f solver "
        "iterations per point, %.1f s\n",
        r.stats.size(), 100 * before / r.stats.size(), 100 * after / r.stats.size(), points,
        points ? iters / points : 0.0, r.seconds);
}
}  // namespace

Command addExtendCommand(CLI::App& root) {
  auto* app =
      addCommand(root, "extend", "raw UVs -> UVs for the whole silhouette (P^e, mass springs)",
                 "UV extension (paper 4.1, P^e): give every foreground pixel (skirt, hair, sleeves) a part and a\n"
                 "UV. Raw UVs outside the mask are dropped; uncovered pixels are labelled from the nearest\n"
                 "body parts inside the mask (torso, arms, legs and head grow; hands and feet only where nothing\n"
                 "else reaches); each new pixel gets a linear extrapolation, then the equilibrium of springs to\n"
                 "its same-part neighbours in texture space (push, then pull; Ceres). Writes OUT/<frame>.npy.");
  struct Flags {
    ExtendJob job;
    ParamTable params;
    std::string json, shard = "0/1";
  };
  auto f = std::make_shared<Flags>();
  ExtendJob& job = f->job;
  app->add_option("--frames", job.frames, "folder of frames (natural order), a video, or one image")->required();
  app->add_option("--iuv", job.iuv, "folder (or one file) of raw IUV maps, DensePose PNG or .npy")->required();
  app->add_option("--out", job.out, "output folder")->required();
  app->add_option("--labels", job.labels,
                  "folder of part maps (8-bit, <frame>.png, 0 = automatic) that override the automatic labels");
  declareJobFlags(f->params, job, job.params.tile);
  addParamFlags(*app, f->params);
  app->add_flag("--png", job.png, "also write DensePose PNGs to OUT/png/");
  app->add_option("--json", f->json, "write per-frame statistics (coverage, points, iterations, forces, times)");
  addDeviceFlags(*app, job.devices);
  addShardFlag(*app, f->shard);
  return {app, [f, app] {
            f->job.shard = shardOf(*app, f->shard);
            f->job.record = outputRecord(*app);
            const ExtendReport r = runExtendJob(f->job);
            printSummary(r);
            if (!f->json.empty()) writeExtendJson(f->json, r);
            return 0;
          }};
}

}  // namespace tuv::cli
