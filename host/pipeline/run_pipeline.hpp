#pragma once
// `tuv run`: the whole pipeline from one JSON config (or flags) into one run folder:
//   synth (only for a generated input) -> extend -> optimize -> relocate -> render -> eval
// and RUN/report/ for people. Every stage's outputs live in RUN/<stage>/ with a key: a hash of
// its parameters, the key of the stage before it and, for the first stage, the names, sizes and
// times of the input files. A stage whose key is unchanged and that finished is skipped; one
// whose key changed is redone from scratch, and so is everything after it (their keys include
// its key); one that was interrupted resumes (its per-frame outputs are kept). The stages
// themselves are in host/pipeline/stages/.
#include <string>
#include <vector>

#include "host/pipeline/run_config.hpp"

namespace tuv {

const std::vector<std::string>& runStages();  // "synth", "extend", ... in order

struct StageOutcome {
  std::string stage;
  std::string status;  // "done", "up to date", "resumed", "waiting for other shards"
  double seconds = 0;  // this run
};
struct RunResult {
  std::vector<StageOutcome> stages;
  fs::path report;    // RUN/report, when the eval stage ran or was up to date
  std::string table;  // the metrics table (Markdown)
};

// Runs the stages `from`..`until` (empty: all). Everything is checked before anything starts.
RunResult runPipeline(const RunConfig& config, const std::string& from = "", const std::string& until = "");

}  // namespace tuv
