// tuv train: the TemporalUV generator from a finished `tuv run` folder (host/pipeline/train_job.hpp).
#include <cmath>
#include <cstdio>

#include "cli/commands.hpp"
#include "host/networks/trainer.hpp"
#include "host/pipeline/train_job.hpp"

namespace tuv::cli {

Command addTrainCommand(CLI::App& root) {
  auto* app =
      addCommand(root, "train", "train the generator G on a finished run: coherent UVs for frames never preprocessed",
                 "Trains TemporalUV's generator (paper section 4.4) on a `tuv run` folder: its input is each\n"
                 "frame's raw IUV, its target the relocated P^f (RUN/relocate/); with --variant v3 the image terms\n"
                 "render T_o (RUN/relocate/texture/texture.png) through G's UVs against the frames. Three phases\n"
                 "as the official scripts: G with D_s and D_t; D_img alone; everything at the lower rate.\n"
                 "Presets: cpu (a small G, 20 to 75 minutes on 2 cores) and paper (30 blocks of 128 channels,\n"
                 "7x7; the paper's 200k steps: a GPU's work). The sizes, steps, rates and loss weights are flags;\n"
                 "0 takes the preset's.\n"
                 "Writes MODEL/model.json, loss.csv, loss.png, samples/, checkpoints/, and generator.safetensors\n"
                 "at the end. Interrupted (even by kill -9), the same command resumes from the last checkpoint\n"
                 "and ends with the same weights. Then: tuv infer --model MODEL --iuv RAW --out DIR");
  struct Flags {
    TrainJob job;
    ParamTable params;
  };
  auto f = std::make_shared<Flags>();
  TrainJob& job = f->job;
  app->add_option("--run", job.run, "a `tuv run` folder finished through relocate")->required();
  app->add_option("--out", job.out, "the model folder")->required();
  app->add_option("--frames", job.frames, "the run's frames, when RUN/run.json is missing (older runs)");
  app->add_option("--iuv", job.iuv, "the run's raw IUV, with --frames");
  job.declare(f->params);
  job.declareOutputs(f->params);
  job.masks.declare(f->params);
  addParamFlags(*app, f->params);
  app->add_flag("--quiet", job.quiet, "no progress lines");
  addDeviceFlags(*app, job.devices);
  return {app, [f] {
            const TrainReport r = runTrainJob(f->job);
            if (r.alreadyDone) return 0;
            std::printf("train: %d steps (%d resumed) in %.1f s, %.3g steps/s; %s\n", r.steps, r.resumedFrom, r.seconds,
                        r.stepsPerSecond, r.generator.string().c_str());
            return 0;
          }};
}

}  // namespace tuv::cli
