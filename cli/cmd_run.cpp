// tuv run: the whole pipeline, resumable, from a config or flags (host/pipeline/run_pipeline.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/core/errors.hpp"
#include "host/pipeline/run_pipeline.hpp"

namespace tuv::cli {

Command addRunCommand(CLI::App& root) {
  auto* app = addCommand(
      root, "run", "the whole pipeline into one run folder, resumable, with a report",
      "Runs synth (for --synth) -> extend -> optimize -> relocate -> render -> eval into RUN/<stage>/\n"
      "and writes RUN/report/ (metrics table, contact sheets, side-by-side video, loss curve).\n"
      "Each stage is keyed by a hash of its parameters, the stage before it and the input files:\n"
      "a rerun with nothing changed skips every stage; a changed parameter reruns its stage and\n"
      "those after it; an interrupted run resumes. Settings come from --config (JSON), then --set\n"
      "KEY=VALUE overrides, then the flags. Keys (type, default):\n" +
          runConfigReference() +
          "Example config: {\"input\": {\"frames\": \"ubc/frames\", \"iuv\": \"ubc/iuv\", \"background\": \"white\"},\n"
          "                 \"optimize\": {\"steps\": 200}}");
  struct Flags {
    std::string config, frames, iuv, out, from, until;
    std::vector<std::string> set;
    bool synth = false;
    int synthFrames = 0;
    MaskFlags mask;
    DeviceFlags device;
  };
  auto f = std::make_shared<Flags>();
  app->add_option("--config", f->config, "a JSON config (keys below; paths relative to the file)");
  app->add_option("--set", f->set, "override one key: --set optimize.steps=100 (repeatable)");
  app->add_option("--frames", f->frames, "input frames (input.frames)");
  app->add_option("--iuv", f->iuv, "raw IUV maps (input.iuv)");
  app->add_flag("--synth", f->synth, "generate the input with `tuv synth` (input.synth; 60 frames of 256x256)");
  app->add_option("--synth-frames", f->synthFrames, "frames to generate (synth.frames)");
  app->add_option("--out", f->out, "the run folder")->required();
  app->add_option("--from", f->from, "first stage to run (those before must be done with these parameters; a stage\n"
                                                    "already up to date is still skipped)");
  app->add_option("--until", f->until, "last stage to run (e.g. --until synth on a cluster before the --shard jobs)");
  addMaskFlags(*app, f->mask);
  addDeviceFlags(*app, f->device);
  return {app, [f, app] {
            RunConfig cfg;
            if (!f->config.empty()) loadRunConfig(f->config, cfg);
            for (const auto& s : f->set) setRunConfigValue(s, cfg);
            if (!f->frames.empty()) cfg.frames = f->frames;
            if (!f->iuv.empty()) cfg.iuv = f->iuv;
            if (f->synth) cfg.synth = true;
            if (f->synthFrames > 0) cfg.synthParams.frames = f->synthFrames;
            if (app->count("--masks")) cfg.masks = f->mask.masks;
            if (app->count("--background")) cfg.background = f->mask.background;
            if (app->count("--black-is-background")) cfg.blackIsBackground = f->mask.blackIsBackground;
            cfg.out = f->out;
            if (app->count("--devices")) cfg.devices = f->device.devices;
            cfg.shard = Shard::parse(f->device.shard);
            const RunResult r = runPipeline(cfg, f->from, f->until);
            std::printf("\nrun: %s\n", cfg.out.string().c_str());
            for (const auto& s : r.stages) {
              if (s.status == "up to date") std::printf("  %-9s %s\n", s.stage.c_str(), s.status.c_str());
              else std::printf("  %-9s %-26s %.1f s\n", s.stage.c_str(), s.status.c_str(), s.seconds);
            }
            if (!r.table.empty()) std::printf("\n%s\nreport: %s/\n", r.table.c_str(), r.report.string().c_str());
            return 0;
          }};
}

}  // namespace tuv::cli
