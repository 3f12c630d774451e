// tuv cluster submit | status: a `tuv run` as SLURM jobs (host/pipeline/cluster_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/pipeline/cluster_job.hpp"

namespace tuv::cli {

namespace {
int printStatus(const fs::path& run) {
  int tasks = 1;
  const std::vector<StageProgress> stages = clusterStatus(run, &tasks);
  std::printf("run %s (%d task(s))\n", run.string().c_str(), tasks);
  for (const StageProgress& p : stages) {
    std::string state = !p.started ? "not started" : p.complete ? "done" : "started, not complete";
    if (p.perFrame) state += ", " + std::to_string(p.done) + "/" + std::to_string(p.total) + " frames";
    if (!p.shardsLeft.empty()) {
      state += ", shards not finished:";
      for (int s : p.shardsLeft) state += " " + std::to_string(s);
    }
    std::printf("  %-9s %s\n", p.stage.c_str(), state.c_str());
  }
  return 0;
}
}  // namespace

Command addClusterCommand(CLI::App& root) {
  auto* app = addCommand(root, "cluster", "tuv run as SLURM batch jobs: submit, status");
  app->require_subcommand(1);
  auto* submit = app->add_subcommand("submit", "write RUN/slurm/'s job scripts and submit them with sbatch");
  submit->footer(
      "\nA job array runs the per-frame stages of the config, one task per shard (each task's\n"
      "`tuv run` takes its --shard from SLURM_ARRAY_TASK_ID); a job that depends on it (afterok)\n"
      "runs relocate, train/infer when enabled, render and eval. Compiled kernels are cached on each\n"
      "node ($TMPDIR, or --node-cache). The run folder must be on a file system every node shares,\n"
      "with flock. A failed or cancelled task: submit again with the same flags; finished frames\n"
      "are kept. Follow with `squeue -j IDS` and `tuv cluster status RUN`.");
  auto s = std::make_shared<ClusterSubmit>();
  submit->add_option("--config", s->config, "the run's JSON config (tuv run --help)")->required();
  submit->add_option("--out", s->out, "the run folder (shared by the nodes)")->required();
  submit->add_option("--tasks", s->tasks, "array tasks: the shards of the per-frame stages")->capture_default_str();
  submit->add_option("--partition", s->partition, "SLURM partition (default: the cluster's)");
  submit->add_option("--time", s->time, "time limit of each job, as sbatch takes it (e.g. 2:00:00)");
  submit->add_option("--cpus-per-task", s->cpusPerTask, "CPUs per task (0: not asked)");
  submit->add_option("--gpus-per-task", s->gpusPerTask, "GPUs per task (0: none)");
  submit->add_option("--sbatch-arg", s->sbatchArgs,
                     "one more sbatch option for both jobs, e.g. --mem=16G (repeatable)");
  submit->add_option("--node-cache", s->nodeCache, "node-local folder for compiled kernels (default: $TMPDIR or /tmp)");
  submit->add_flag("--dry-run", s->dryRun, "write and print the scripts, submit nothing");
  auto* status = app->add_subcommand("status", "each stage's frames done, and the shards not finished");
  auto run = std::make_shared<fs::path>();
  status->add_option("run", *run, "the run folder")->required();
  return {app, [s, status, run] {
            if (status->parsed()) return printStatus(*run);
            const ClusterScripts scripts = writeClusterScripts(*s);
            if (s->dryRun) {
              std::printf("# %s\n%s\n# %s (sbatch --dependency=afterok:<the array job>)\n%s",
                          scripts.shards.string().c_str(), scripts.shardsText.c_str(), scripts.finish.string().c_str(),
                          scripts.finishText.c_str());
              return 0;
            }
            const ClusterJobs jobs = submitClusterJobs(*s, scripts);
            std::printf("cluster: array job %s (%d task(s)), then job %s (afterok)\n", jobs.shards.c_str(), s->tasks,
                        jobs.finish.c_str());
            std::printf("follow: squeue -j %s,%s   tuv cluster status %s\n", jobs.shards.c_str(), jobs.finish.c_str(),
                        s->out.string().c_str());
            return 0;
          }};
}

}  // namespace tuv::cli
