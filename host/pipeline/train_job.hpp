#pragma once
// `tuv train`: the TemporalUV generator trained on a finished `tuv run` folder.
// Network input: each frame's raw IUV (the run's input); target: its P^f (RUN/relocate/<frame>.npy);
// image terms (v3): the frames, black outside their masks, and T_o (RUN/relocate/texture/texture.png).
// The run's input comes from RUN/run.json (written by `tuv run`), or from --frames and --iuv.
//
// The model folder:
//   MODEL/model.json                  what was trained: the options (presets resolved), the
//                                     frames, their size, the atlas tile; a rerun with other
//                                     settings is refused, the same command resumes
//   MODEL/checkpoints/step-N.safetensors  every network and optimizer (Trainer::save), the last two
//   MODEL/loss.csv, MODEL/loss.png    one row per --log-every steps; the curves
//   MODEL/samples/step-N.png          frames | T_o through P^f | T_o through P^g | P^g's IUV
//   MODEL/generator.safetensors       G's weights once training is done (what `tuv infer` reads)
// Killed at any point, the same command resumes from the last checkpoint and gives the same
// weights, loss rows and samples as a run never stopped.
#include <string>
#include <vector>

#include "host/io/frames.hpp"
#include "host/networks/trainer.hpp"
#include "host/pipeline/job.hpp"
#include "host/pipeline/model_folder.hpp"  // readTrainedModel, loadGenerator

namespace tuv {

struct TrainJob : SequenceJob {
  fs::path run, out;     // the run folder; the model folder
  fs::path frames, iuv;  // the run's input, when RUN/run.json does not say it
  MaskOptions masks;     // with --frames: how their masks are found
  int first = 0;         // the frames trained on: first .. first + count - 1 (0 = to the end)
  int count = 0;
  TrainOptions options;
  int checkpointEvery = 250, sampleEvery = 500, logEvery = 10;
  // The training's parameters (`tuv train`; `train.*` in `tuv run`): the options and the frames.
  void declare(ParamTable& table);
  // The job's bookkeeping: checkpoints, samples and loss rows (not part of what is learnt).
  void declareOutputs(ParamTable& table);
};

struct TrainReport {
  int steps = 0, resumedFrom = 0;  // the steps done in all, and the checkpoint it started from
  double seconds = 0, stepsPerSecond = 0;
  std::vector<double> losses;  // the last row (lossColumns())
  fs::path generator;          // MODEL/generator.safetensors
  bool alreadyDone = false;
};

TrainReport runTrainJob(const TrainJob& job);

}  // namespace tuv
