#pragma once
// `tuv run`'s settings: one JSON config (or flags), whose keys are the stages' own parameter
// tables (host/core/params.hpp) in sections: input.*, synth.*, tile, import.*, extend.*, optimize.*,
// relocate.*, report.*. `tuv run --help` lists them with their types, defaults and ranges.
#include <string>

#include "host/core/params.hpp"
#include "host/io/frames.hpp"
#include "host/orchestrator/scheduler.hpp"
#include "host/pipeline/extend_job.hpp"
#include "host/pipeline/import_job.hpp"
#include "host/pipeline/infer_job.hpp"
#include "host/pipeline/optimize_job.hpp"
#include "host/pipeline/relocate_job.hpp"
#include "host/pipeline/train_job.hpp"
#include "host/synth/synth.hpp"

namespace tuv {

struct RunConfig {
  // input: frames + raw IUV (or a DensePose dump, imported into RUN/import/), or a generated
  // `tuv synth` sequence
  fs::path frames, iuv, densepose;
  MaskOptions masks;
  bool synth = false;
  SynthParams synthParams;
  int tile = 200;
  // Each stage's parameters, as its job takes them; the stage fills in the paths and devices.
  DensePoseImportJob densePoseImport;  // import.*: how the dump becomes raw IUV
  ExtendJob extend;
  OptimizeJob optimize;
  RelocateJob relocate;
  bool trainEnabled = false, inferEnabled = false;  // the generator: trained on the run, run on its frames
  TrainJob train;
  InferJob infer;
  fs::path retexture;  // report: atlas for the re-textured video (empty: a generated grid)
  fs::path lpips;      // eval: LPIPS model
  double fps = 25;
  // not part of any stage's key
  fs::path out;
  std::string devices;
  Shard shard;
  bool quiet = false;

  // The config's keys, bound to this config's fields.
  void declare(ParamTable& table);
  // Every value in its range, and the inputs consistent (frames + iuv, or synth); UsageError
  // naming the key otherwise.
  void validate() const;
};

// Reads a JSON config into `config` (paths relative to the config file's folder). Throws
// UsageError "config FILE: ..." naming an unknown key or a value the key does not take.
void loadRunConfig(const fs::path& file, RunConfig& config);
// Where a run folder's input is (RUN/run.json), written by `tuv run`.
struct RunInput {
  fs::path frames, iuv;
  MaskOptions masks;
};
void writeRunInput(const fs::path& run, const RunInput& input);
RunInput readRunInput(const fs::path& run);  // InputError naming RUN/run.json

// One "key=value" override (--set optimize.steps=100), parsed and checked as the key's type.
void setRunConfigValue(const std::string& assignment, RunConfig& config);
// The keys with their types, defaults and ranges, for --help and the README.
std::string runConfigReference();

}  // namespace tuv
