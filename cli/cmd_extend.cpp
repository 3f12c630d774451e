// tuv extend: raw UVs -> UVs covering the whole silhouette (host/pipeline/extend_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/core/errors.hpp"
#include "host/pipeline/extend_job.hpp"

namespace tuv::cli {

Command addExtendCommand(CLI::App& root) {
  auto* app = addCommand(
      root, "extend", "raw UVs -> UVs for the whole silhouette (P^e, mass springs)",
      "UV extension (paper 4.1, P^e): give every foreground pixel (skirt, hair, sleeves) a part and a\n"
      "UV. Raw UVs outside the mask are dropped; uncovered pixels are labelled from the nearest\n"
      "body parts inside the mask (torso, arms, legs and head grow; hands and feet only where nothing\n"
      "else reaches); each new pixel gets a linear extrapolation, then the equilibrium of springs to\n"
      "its same-part neighbours in texture space (push, then pull; Ceres). Writes OUT/<frame>.npy.");
  struct Flags {
    std::string frames, iuv, out, labels, layout = "densepose", json;
    int tile = 200, window = 40, stride = 2, freeTexels = 16;
    bool png = false, blackSpill = false;
    MaskFlags mask;
    DeviceFlags device;
  };
  auto f = std::make_shared<Flags>();
  app->add_option("--frames", f->frames, "folder of frames (natural order), a video, or one image")->required();
  app->add_option("--iuv", f->iuv, "folder (or one file) of raw IUV maps, DensePose PNG or .npy")->required();
  app->add_option("--out", f->out, "output folder")->required();
  app->add_option("--labels", f->labels,
                  "folder of part maps (8-bit, <frame>.png, 0 = automatic) that override the automatic labels");
  app->add_option("--layout", f->layout, "densepose (24 parts) or single (SMPL-style UV, one chart, part 1)")
      ->capture_default_str();
  app->add_option("--tile", f->tile, "atlas tile size N (springs are measured in texels)")->capture_default_str();
  app->add_option("--window", f->window, "spring window in pixels (the paper's 40 x 40)")->capture_default_str();
  app->add_option("--stride", f->stride, "springs to every stride-th pixel of the window")->capture_default_str();
  app->add_option("--free-texels", f->freeTexels,
                  "move a point that lands on a used texel to the nearest free one within this radius (0 = off)")
      ->capture_default_str();
  app->add_flag("--black-raw-is-spill", f->blackSpill,
                "drop raw UVs on pure-black pixels and extend them like uncovered pixels (alpha-matted frames "
                "zero faint edge pixels, where DensePose overshoots)");
  app->add_flag("--png", f->png, "also write DensePose PNGs to OUT/png/");
  app->add_option("--json", f->json, "write per-frame statistics (coverage, points, iterations, forces, times)");
  addMaskFlags(*app, f->mask);
  addDeviceFlags(*app, f->device);
  return {app, [f, app] {
            ExtendJob job;
            job.frames = f->frames;
            job.iuv = f->iuv;
            job.out = f->out;
            job.labels = f->labels;
            job.masks = maskOptions(f->mask);
            if (f->layout != "densepose" && f->layout != "single")
              throw UsageError("--layout must be densepose or single, not '" + f->layout + "'");
            if (f->window < 2 || f->stride < 1 || f->tile < 2) throw UsageError("--window >= 2, --stride >= 1, --tile >= 2");
            job.params.singleChart = f->layout == "single";
            job.params.tile = f->tile;
            job.params.window = f->window;
            job.params.stride = f->stride;
            job.params.freeTexelRadius = std::max(0, f->freeTexels);
            job.png = f->png;
            job.blackRawIsSpill = f->blackSpill;
            job.devices = f->device.devices;
            job.shard = Shard::parse(f->device.shard);
            job.record = outputRecord(*app);
            const ExtendReport r = runExtendJob(job);
            double before = 0, after = 0, iters = 0;
            size_t points = 0;
            for (const auto& [name, s] : r.stats) {
              before += s.coverageBefore;
              after += s.coverageAfter;
              iters += s.meanIterations * s.pointsAdded;
              points += s.pointsAdded;
            }
            if (!r.stats.empty())
              std::printf("extend: %zu frame(s): coverage of the mask %.1f %% -> %.1f %%, %zu points added, %.1f solver "
                          "iterations per point, %.1f s\n",
                          r.stats.size(), 100 * before / r.stats.size(), 100 * after / r.stats.size(), points,
                          points ? iters / points : 0.0, r.seconds);
            if (!f->json.empty()) writeExtendJson(f->json, r);
            return 0;
          }};
}

}  // namespace tuv::cli
