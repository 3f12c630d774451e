// tuv synth: a synthetic clothed-person sequence with ground truth (host/synth/synth.hpp).
#include <cstdio>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "host/core/atlas_params.hpp"
#include "host/core/errors.hpp"
#include "host/pipeline/synth_job.hpp"

namespace tuv::cli {

Command addSynthCommand(CLI::App& root) {
  auto* app =
      addCommand(root, "synth", "a synthetic clothed-person sequence with ground truth",
                 "Generate a synthetic sequence with ground truth: a figure of DensePose parts walking and\n"
                 "swaying in a loose garment and hair, textured from one atlas. Writes OUT/frames/ (RGBA),\n"
                 "OUT/iuv/ (raw DensePose-like IUV: body only, with jitter, part errors, folds, holes, spill),\n"
                 "OUT/gt/texture.png, OUT/gt/iuv/*.npy (true UVs of every foreground pixel), OUT/gt/flow/*.flo\n"
                 "(true forward flow), OUT/gt/occlusion/*.png, OUT/meta.json and OUT/contact_sheet.png.\n"
                 "The same arguments give the same bytes; a rerun completes an interrupted one.");
  struct Flags {
    SynthJob job;
    ParamTable params;
    std::string size, json;
  };
  auto f = std::make_shared<Flags>();
  SynthJob& job = f->job;
  app->add_option("--out", job.out, "output folder")->required();
  job.params.declare(f->params);
  declareTile(f->params, job.params.tile);
  addParamFlags(*app, f->params);
  app->add_option("--size", f->size, "frame size WxH: --width and --height at once (e.g. 256x256)");
  app->add_option("--json", f->json, "write a summary (raw IUV coverage per frame) to this file");
  addDeviceFlags(*app, job.devices);
  return {app, [f, app] {
            SynthParams& p = f->job.params;
            if (!f->size.empty() && (app->count("--width") || app->count("--height")))
              throw UsageError("--size sets --width and --height: give one or the other");
            if (!f->size.empty()) {
              int w = 0, h = 0;
              char x = 0, extra = 0;
              if (std::sscanf(f->size.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X'))
                throw UsageError("--size must be WxH, e.g. 256x256, not '" + f->size + "'");
              f->params.at("width", "--size").assign(w, "--size");
              f->params.at("height", "--size").assign(h, "--size");
            }
            const SynthReport r = runSynth(f->job);
            double sum = 0;
            int n = 0;
            for (double c : r.rawCoverage)
              if (c >= 0) sum += c, ++n;
            if (n > 0)
              std::printf("synth: raw IUV covers %.1f %% of the foreground (mean over %d new frames)\n", 100 * sum / n,
                          n);
            const std::string out = f->job.out.string();
            std::printf("synth: %d frames of %dx%d in %s/ (%.1f s); see %s/contact_sheet.png\n", p.frames, p.width,
                        p.height, out.c_str(), r.seconds, out.c_str());
            if (!f->json.empty()) {
              nlohmann::json j = {
                  {"command", "synth"}, {"out", out}, {"seconds", r.seconds}, {"raw_coverage", r.rawCoverage}};
              writeFileAtomic(f->json, j.dump(2) + "\n");
            }
            return 0;
          }};
}

}  // namespace tuv::cli
