#pragma once
// `tuv cluster`: a `tuv run` as SLURM batch jobs, with SLURM doing the launching. One
// job array runs the per-frame stages, a task per shard (each `tuv run` finds its shard in
// SLURM_ARRAY_TASK_ID); a job that depends on it (afterok) runs the stages that need every frame.
// Both are plain `tuv run`s of one config into one run folder, so a task that is requeued, run
// twice or resubmitted keeps the frames it finished and writes the same files.
//   RUN/slurm/shards.sbatch, finish.sbatch   the scripts (sbatch-able by hand too)
//   RUN/slurm/cluster.json                   tasks and job ids, for `tuv cluster status`
//   RUN/slurm/logs/shard-<i>.log, finish.log what the jobs printed
#include <string>
#include <vector>

#include "host/core/files.hpp"

namespace tuv {

struct ClusterSubmit {
  fs::path config, out;
  int tasks = 4;
  std::string partition, time;           // "" = the cluster's default
  int cpusPerTask = 0, gpusPerTask = 0;  // 0 = not asked for
  std::vector<std::string> sbatchArgs;   // more #SBATCH lines, as given ("--mem=8G")
  fs::path nodeCache;                    // "" = $TMPDIR (else /tmp) on each node, at run time
  bool dryRun = false;
};

struct ClusterScripts {
  fs::path shards, finish;
  std::string shardsText, finishText;
};
// Checks the config (as `tuv run` would) and writes RUN/slurm/'s scripts; UsageError on a bad
// config or flag, before anything is written.
ClusterScripts writeClusterScripts(const ClusterSubmit& submit);

struct ClusterJobs {
  std::string shards, finish;  // SLURM job ids
};
// sbatch --parsable for both, the second with --dependency=afterok on the first; records them
// in RUN/slurm/cluster.json. Error naming sbatch when it fails.
ClusterJobs submitClusterJobs(const ClusterSubmit& submit, const ClusterScripts& scripts);

// `tuv cluster status`: per stage of the run, frames done of all, and (per-frame stages) the
// shards with frames left.
struct StageProgress {
  std::string stage;
  bool started = false, complete = false;
  size_t done = 0, total = 0;   // frames with their output (per-frame outputs only)
  bool perFrame = false;        // a stage with one output per frame
  std::vector<int> shardsLeft;  // of the recorded tasks, those with frames left
};
std::vector<StageProgress> clusterStatus(const fs::path& run, int* tasks = nullptr);

}  // namespace tuv
