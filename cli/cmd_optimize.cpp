// tuv optimize: UV optimization (P^o) on the devices (host/pipeline/optimize_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/core/errors.hpp"
#include "host/pipeline/optimize_job.hpp"

namespace tuv::cli {

Command addOptimizeCommand(CLI::App& root) {
  auto* app = addCommand(
      root, "optimize", "UVs that rebuild each frame from its own texture (P^o, OpenCL)",
      "UV optimization (paper 4.2, P^o): move each pixel's UV inside its tile to minimise\n"
      "  255^2 mean (I - T_P(P))^2 + alpha1 mean |grad P|^2 + alpha2 mean |Hessian P|^2\n"
      "where T_P is the frame splatted through P itself (so P is found that rebuilds the frame from\n"
      "its own texture with smooth UVs). Gradient through both the lookup and the texture, on the\n"
      "OpenCL devices, frames split across them. Writes OUT/<frame>.npy and OUT/loss/<frame>.csv.");
  struct Flags {
    std::string frames, iuv, out, method = "adam", json;
    int tile = 200, steps = 300, lossEvery = 10, levels = 1;
    double rate = 0.05, alpha1 = 100, alpha2 = 10, image = 1, tolerance = 0;
    bool png = false, plot = false;
    MaskFlags mask;
    DeviceFlags device;
  };
  auto f = std::make_shared<Flags>();
  app->add_option("--frames", f->frames, "folder of frames (natural order), a video, or one image")->required();
  app->add_option("--iuv", f->iuv, "folder (or one file) of IUV maps to optimise, usually `tuv extend` output")->required();
  app->add_option("--out", f->out, "output folder")->required();
  app->add_option("--method", f->method, "adam, or gd (plain gradient descent, the paper's)")->capture_default_str();
  app->add_option("--steps", f->steps, "steps per frame")->capture_default_str()->check(CLI::Range(1, 1000000));
  app->add_option("--rate", f->rate, "learning rate (adam: texels per step; gd: per unit of gradient, the paper's 10)")
      ->capture_default_str();
  app->add_option("--alpha1", f->alpha1, "weight of the first-order smoothness term")->capture_default_str();
  app->add_option("--alpha2", f->alpha2, "weight of the second-order (Hessian) term")->capture_default_str();
  app->add_option("--image-weight", f->image, "weight of the image term (0: smoothness only)")->capture_default_str();
  app->add_option("--loss-every", f->lossEvery, "record the loss every this many steps")->capture_default_str();
  app->add_option("--tolerance", f->tolerance,
                  "stop a frame early when its loss falls by less than this fraction over --loss-every steps")
      ->capture_default_str();
  app->add_option("--levels", f->levels,
                  "coarse to fine: first optimise 2x, 4x ... smaller copies (--steps each), 1 = off")
      ->capture_default_str()
      ->check(CLI::Range(1, 8));
  app->add_option("--tile", f->tile, "atlas tile size N")->capture_default_str();
  app->add_flag("--png", f->png, "also write DensePose PNGs (OUT/png/<frame>_IUV.png)");
  app->add_flag("--plot", f->plot, "also draw each frame's loss curve (OUT/loss/<frame>.png)");
  app->add_option("--json", f->json, "write a summary (loss before/after, steps, time per frame)");
  addMaskFlags(*app, f->mask);
  addDeviceFlags(*app, f->device);
  return {app, [f, app] {
            OptimizeJob job;
            job.frames = f->frames;
            job.iuv = f->iuv;
            job.out = f->out;
            job.masks = maskOptions(f->mask);
            job.params.method = f->method;
            job.params.steps = f->steps;
            job.params.rate = f->rate;
            job.params.weights = {f->image, f->alpha1, f->alpha2};
            job.params.lossEvery = f->lossEvery;
            job.params.tolerance = f->tolerance;
            job.params.levels = f->levels;
            job.tile = f->tile;
            job.png = f->png;
            job.plot = f->plot;
            job.devices = f->device.devices;
            job.shard = Shard::parse(f->device.shard);
            job.record = outputRecord(*app);
            if (!(f->rate > 0) || f->tile < 2) throw UsageError("--rate must be > 0 and --tile >= 2");
            const OptimizeReport r = runOptimizeJob(job);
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
