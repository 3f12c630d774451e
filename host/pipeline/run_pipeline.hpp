#pragma once
// `tuv run`: the whole pipeline from one JSON config (or flags) into one run folder:
//   synth (only for a generated input) -> extend -> optimize -> relocate -> render -> eval
// and RUN/report/ for people. Every stage's outputs live in RUN/<stage>/ with a key: a hash of
// its parameters, the key of the stage before it and, for the first stage, the names, sizes and
// times of the input files. A stage whose key is unchanged and that finished is skipped; one
// whose key changed is redone from scratch, and so is everything after it (their keys include
// its key); one that was interrupted resumes (its per-frame outputs are kept).
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "host/io/frames.hpp"
#include "host/optimize/optimizer.hpp"
#include "host/orchestrator/scheduler.hpp"
#include "host/pipeline/extend_job.hpp"
#include "host/synth/synth.hpp"
#include "host/relocate/relocation.hpp"

namespace tuv {

struct RunConfig {
  // input: frames + raw IUV, or a generated `tuv synth` sequence
  fs::path frames, iuv, masks;
  std::string background = "auto";
  bool blackIsBackground = false;
  bool synth = false;
  SynthParams synthParams;
  int tile = 200;
  ExtendParams extend;
  bool blackRawIsSpill = false;
  OptimizeParams optimize;
  RelocateParams relocate;
  std::string flow = "farneback";  // relocate.flow, parsed when the run starts
  std::string reference = "0";
  bool independent = false, chain = true, fill = true;
  fs::path retexture;  // report: atlas for the re-textured video (empty: a generated grid)
  fs::path lpips;      // eval: LPIPS model
  double fps = 25;
  // not part of any stage's key
  fs::path out;
  std::string devices;
  Shard shard;
  bool quiet = false;
};

// The config's keys, dotted ("optimize.steps"), with their types and defaults, for --help and
// the README.
std::string runConfigReference();

// Reads a JSON config into `config` (paths relative to the config file's folder). Throws
// UsageError "config FILE: ..." naming an unknown key or a key of the wrong type.
void loadRunConfig(const fs::path& file, RunConfig& config);
// One "key=value" override (--set optimize.steps=100); the value parses as the key's type.
void setRunConfigValue(const std::string& assignment, RunConfig& config);

const std::vector<std::string>& runStages();  // "synth", "extend", ... in order

struct StageOutcome {
  std::string stage;
  std::string status;  // "done", "up to date", "resumed", "waiting for other shards"
  double seconds = 0;  // this run
};
struct RunResult {
  std::vector<StageOutcome> stages;
  fs::path report;  // RUN/report, when the eval stage ran or was up to date
  std::string table;  // the metrics table (Markdown)
};

// Runs the stages `from`..`until` (empty: all). Everything is checked before anything starts.
RunResult runPipeline(const RunConfig& config, const std::string& from = "", const std::string& until = "");

}  // namespace tuv
