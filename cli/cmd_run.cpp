// tuv run: the whole pipeline, resumable, from a config or flags (host/pipeline/run_pipeline.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/pipeline/run_pipeline.hpp"

namespace tuv::cli {

namespace {
struct RunFlags {
  std::string config, from, until, shard = "0/1";
  std::vector<std::string> set;
  RunConfig flags;  // what the flags say; only the flags given override the config
  ParamTable params, synth;
};

// The config file, then --set, then the flags given.
RunConfig configOf(const RunFlags& f, const CLI::App& app) {
  RunConfig cfg;
  if (!f.config.empty()) loadRunConfig(f.config, cfg);
  for (const auto& s : f.set) setRunConfigValue(s, cfg);
  const RunConfig& given = f.flags;
  if (!given.frames.empty()) cfg.frames = given.frames;
  if (!given.iuv.empty()) cfg.iuv = given.iuv;
  if (!given.densepose.empty()) cfg.densepose = given.densepose;
  if (given.synth) cfg.synth = true;
  if (app.count("--synth-frames")) cfg.synthParams.frames = given.synthParams.frames;
  if (app.count("--masks")) cfg.masks.folder = given.masks.folder;
  if (app.count("--background")) cfg.masks.background = given.masks.background;
  if (app.count("--black-is-background")) cfg.masks.blackIsBackground = given.masks.blackIsBackground;
  cfg.out = given.out;
  if (app.count("--devices")) cfg.devices = given.devices;
  cfg.shard = shardOf(app, f.shard);
  return cfg;
}

// Each stage's outcome, then the metrics table.
void printRun(const RunConfig& cfg, const RunResult& r) {
  std::printf("\nrun: %s\n", cfg.out.string().c_str());
  for (const auto& s : r.stages) {
    if (s.status == "up to date")
      std::printf("  %-9s %s\n", s.stage.c_str(), s.status.c_str());
    else
      std::printf("  %-9s %-26s %.1f s\n", s.stage.c_str(), s.status.c_str(), s.seconds);
  }
  if (!r.table.empty()) std::printf("\n%s\nreport: %s/\n", r.table.c_str(), r.report.string().c_str());
}
}  // namespace

Command addRunCommand(CLI::App& root) {
  auto* app = addCommand(
      root, "run", "the whole pipeline into one run folder, resumable, with a report",
      "Runs synth (for --synth) or import (for --densepose) -> masks -> extend -> optimize -> relocate\n"
      "(-> train -> infer when enabled) -> render -> eval into RUN/<stage>/ (masks: tuv masks)\n"
      "and writes RUN/report/ (metrics table, contact sheets, side-by-side video, loss curve).\n"
      "Each stage is keyed by a hash of its parameters, the stage before it and the input files:\n"
      "a rerun with nothing changed skips every stage; a changed parameter reruns its stage and\n"
      "those after it; an interrupted run resumes. Settings come from --config (JSON), then --set\n"
      "KEY=VALUE overrides, then the flags. Keys (type, default, values):\n" +
          runConfigReference() +
          "Example config: {\"input\": {\"frames\": \"ubc/frames\", \"iuv\": \"ubc/iuv\", \"background\": \"white\"},\n"
          "                 \"optimize\": {\"steps\": 200}}");
  auto f = std::make_shared<RunFlags>();
  app->add_option("--config", f->config, "a JSON config (keys below; paths relative to the file)");
  app->add_option("--set", f->set, "override one key: --set optimize.steps=100 (repeatable)");
  app->add_option("--frames", f->flags.frames, "input frames (input.frames)");
  app->add_option("--iuv", f->flags.iuv, "raw IUV maps (input.iuv)");
  app->add_option("--densepose", f->flags.densepose,
                  "a detectron2 DensePose dump instead of --iuv (input.densepose; `tuv import densepose`)");
  app->add_flag("--synth", f->flags.synth, "generate the input with `tuv synth` (input.synth; 60 frames of 256x256)");
  f->flags.synthParams.declare(f->synth.section("synth"));
  f->synth.setFlag("synth.frames", "--synth-frames");  // --frames is the input's
  addParamFlags(*app, f->synth, {"synth.frames"});
  f->flags.masks.declare(f->params);
  addParamFlags(*app, f->params);
  app->add_option("--out", f->flags.out, "the run folder")->required();
  app->add_option("--from", f->from,
                  "first stage to run (those before must be done with these parameters; a stage\n"
                  "already up to date is still skipped)");
  app->add_option("--until", f->until, "last stage to run (e.g. --until synth on a cluster before the --shard jobs)");
  addDeviceFlags(*app, f->flags.devices);
  addShardFlag(*app, f->shard);
  return {app, [f, app] {
            const RunConfig cfg = configOf(*f, *app);
            printRun(cfg, runPipeline(cfg, f->from, f->until));
            return 0;
          }};
}

}  // namespace tuv::cli
