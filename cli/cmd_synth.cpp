// tuv synth: a synthetic clothed-person sequence with ground truth (host/synth/synth.hpp).
#include <cstdio>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "host/core/errors.hpp"
#include "host/pipeline/synth_job.hpp"

namespace tuv::cli {

Command addSynthCommand(CLI::App& root) {
  auto* app = addCommand(
      root, "synth", "a synthetic clothed-person sequence with ground truth",
      "Generate a synthetic sequence with ground truth: a figure of DensePose parts walking and\n"
      "swaying in a loose garment and hair, textured from one atlas. Writes OUT/frames/ (RGBA),\n"
      "OUT/iuv/ (raw DensePose-like IUV: body only, with jitter, part errors, folds, holes, spill),\n"
      "OUT/gt/texture.png, OUT/gt/iuv/*.npy (true UVs of every foreground pixel), OUT/gt/flow/*.flo\n"
      "(true forward flow), OUT/gt/occlusion/*.png, OUT/meta.json and OUT/contact_sheet.png.\n"
      "The same arguments give the same bytes; a rerun completes an interrupted one.");
  struct Flags {
    std::string out, size = "256x256", garment = "skirt", motion = "small", json;
    int frames = 60, tile = 200;
    uint64_t seed = 1;
    double noise = 1.0;
    DeviceFlags device;
  };
  auto f = std::make_shared<Flags>();
  app->add_option("--out", f->out, "output folder")->required();
  app->add_option("--frames", f->frames, "number of frames")->capture_default_str();
  app->add_option("--size", f->size, "frame size WxH")->capture_default_str();
  app->add_option("--seed", f->seed, "random seed (texture and raw-IUV defects)")->capture_default_str();
  app->add_option("--garment", f->garment, "skirt, dress, trousers or none")->capture_default_str();
  app->add_option("--motion", f->motion, "small or large")->capture_default_str();
  app->add_option("--noise", f->noise, "scale of the raw IUV's defects, 0 (clean) to 4")->capture_default_str();
  app->add_option("--tile", f->tile, "atlas tile size N")->capture_default_str();
  app->add_option("--json", f->json, "write a summary (raw IUV coverage per frame) to this file");
  addDeviceFlags(*app, f->device, false);
  return {app, [f] {
            SynthJob job;
            int w = 0, h = 0;
            char x = 0, extra = 0;
            if (std::sscanf(f->size.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X'))
              throw UsageError("--size must be WxH, e.g. 256x256, not '" + f->size + "'");
            job.params.width = w;
            job.params.height = h;
            job.params.frames = f->frames;
            job.params.seed = f->seed;
            job.params.garment = f->garment;
            job.params.motion = f->motion;
            job.params.noise = f->noise;
            job.params.tile = f->tile;
            job.out = f->out;
            job.devices = f->device.devices;
            const SynthReport r = runSynth(job);
            double sum = 0;
            int n = 0;
            for (double c : r.rawCoverage)
              if (c >= 0) sum += c, ++n;
            if (n > 0) std::printf("synth: raw IUV covers %.1f %% of the foreground (mean over %d new frames)\n", 100 * sum / n, n);
            std::printf("synth: %d frames of %dx%d in %s/ (%.1f s); see %s/contact_sheet.png\n", f->frames, w, h,
                        f->out.c_str(), r.seconds, f->out.c_str());
            if (!f->json.empty()) {
              nlohmann::json j = {{"command", "synth"}, {"out", f->out}, {"seconds", r.seconds},
                                  {"raw_coverage", r.rawCoverage}};
              writeFileAtomic(f->json, j.dump(2) + "\n");
            }
            return 0;
          }};
}

}  // namespace tuv::cli
