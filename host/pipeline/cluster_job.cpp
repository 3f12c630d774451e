#include "host/pipeline/cluster_job.hpp"

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "host/core/errors.hpp"
#include "host/core/process.hpp"
#include "host/io/frames.hpp"
#include "host/orchestrator/scheduler.hpp"
#include "host/pipeline/run_config.hpp"
#include "host/pipeline/run_pipeline.hpp"
#include "host/pipeline/stage.hpp"

namespace tuv {

namespace {
// A word for a bash script: single-quoted.
std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The script of one job: its #SBATCH lines, the node-local kernel caches, then `tuv run`.
std::string script(const ClusterSubmit& s, const std::string& what, const std::string& name,
                   const std::vector<std::string>& own, const std::string& run) {
  std::ostringstream o;
  o << "#!/bin/bash\n# Written by `tuv cluster submit`: " << what << "\n";
  o << "#SBATCH --job-name=" << name << "\n";
  for (const std::string& line : own) o << "#SBATCH " << line << "\n";
  if (!s.partition.empty()) o << "#SBATCH --partition=" << s.partition << "\n";
  if (!s.time.empty()) o << "#SBATCH --time=" << s.time << "\n";
  if (s.cpusPerTask > 0) o << "#SBATCH --cpus-per-task=" << s.cpusPerTask << "\n";
  if (s.gpusPerTask > 0) o << "#SBATCH --gpus-per-task=" << s.gpusPerTask << "\n";
  for (const std::string& a : s.sbatchArgs) o << "#SBATCH " << a << "\n";
  o << "set -euo pipefail\n";
  o << "# Compiled kernels (tuv's and PoCL's) cached on the node, not on the shared file system.\n";
  const std::string cache = s.nodeCache.empty() ? "${TMPDIR:-/tmp}" : quoted(absoluteNormal(s.nodeCache).string());
  o << "cache=" << cache << "/tuv-kernels-$(id -u)\n";
  // A cache another user can write to would have us run the kernels they put there: only a
  // folder of ours that no one else may write to, else a new private one for this job.
  o << "mkdir -p -m 700 \"$cache\" 2>/dev/null || true\n";
  o << "if [ -L \"$cache\" ] || [ ! -O \"$cache\" ] || [ -n \"$(find \"$cache\" -maxdepth 0 -perm /022)\" ]; then\n";
  o << "  echo \"tuv: $cache is not private to $(id -un): a new kernel cache for this job\" >&2\n";
  o << "  cache=$(mktemp -d)\n";
  o << "  trap 'rm -rf \"$cache\"' EXIT  # the job's own, removed when it ends\n";
  o << "fi\n";
  o << "export TUV_CACHE_DIR=$cache/tuv POCL_CACHE_DIR=$cache/pocl\n";
  // Not exec'd, so that the EXIT trap can remove a job's own cache; SLURM signals every process of
  // the job (scancel, the time limit), tuv included.
  o << run << "\n";
  return o.str();
}

fs::path selfExecutable() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path("tuv") : self;
}
}  // namespace

ClusterScripts writeClusterScripts(const ClusterSubmit& s) {
  if (s.tasks < 1 || s.tasks > 100000) throw UsageError("--tasks must be 1..100000, not " + std::to_string(s.tasks));
  if (s.cpusPerTask < 0 || s.gpusPerTask < 0) throw UsageError("--cpus-per-task and --gpus-per-task must be >= 0");
  for (const std::string& a : s.sbatchArgs)
    if (a.rfind("--", 0) != 0 || a.find('\n') != std::string::npos)
      throw UsageError("--sbatch-arg " + a + ": expected one sbatch option such as --mem=8G");
  if (s.out.empty()) throw UsageError("cluster submit: give --out");
  RunConfig cfg;  // refused here rather than in every task
  loadRunConfig(s.config, cfg);
  cfg.out = s.out;
  cfg.validate();

  const fs::path dir = absoluteNormal(s.out) / "slurm", logs = dir / "logs";
  const std::string run = quoted(selfExecutable().string()) + " run --config " +
                          quoted(absoluteNormal(s.config).string()) + " --out " +
                          quoted(absoluteNormal(s.out).string());
  ClusterScripts out;
  out.shards = dir / "shards.sbatch";
  out.finish = dir / "finish.sbatch";
  out.shardsText =
      script(s, "the per-frame stages, one array task per shard (its --shard from SLURM_ARRAY_TASK_ID)", "tuv-shards",
             {"--array=0-" + std::to_string(s.tasks - 1), "--output=" + (logs / "shard-%a.log").string()}, run);
  out.finishText = script(s, "the stages that need every frame, once every shard is done", "tuv-finish",
                          {"--output=" + (logs / "finish.log").string()}, run + " --shard 0/1");
  makeOutputFolder(logs);
  writeFileAtomic(out.shards, out.shardsText);
  writeFileAtomic(out.finish, out.finishText);
  return out;
}

namespace {
// sbatch --parsable ARGS: the job id it prints ("12" or "12;cluster").
std::string sbatch(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<std::string> argv{"sbatch", "--parsable"};
  argv.insert(argv.end(), args.begin(), args.end());
  int status = 0;
  try {
    status = runProcess(argv, log);
  } catch (const Error& e) {
    throw Error(std::string(e.what()) + " (SLURM's sbatch must be on PATH: run on a login node)");
  }
  const std::string last = lastLineOf(log);
  if (status != 0) throw Error("sbatch failed (exit " + std::to_string(status) + "): " + last);
  const std::string id = last.substr(0, last.find(';'));
  if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
    throw Error("sbatch printed '" + last + "', not a job id");
  return id;
}
}  // namespace

ClusterJobs submitClusterJobs(const ClusterSubmit& s, const ClusterScripts& scripts) {
  const fs::path log = scripts.shards.parent_path() / "logs" / "sbatch.log";
  ClusterJobs jobs;
  jobs.shards = sbatch({scripts.shards.string()}, log);
  jobs.finish = sbatch({"--dependency=afterok:" + jobs.shards, scripts.finish.string()}, log);
  const nlohmann::json record{{"tasks", s.tasks},
                              {"config", absoluteNormal(s.config).string()},
                              {"shards_job", jobs.shards},
                              {"finish_job", jobs.finish}};
  writeFileAtomic(scripts.shards.parent_path() / "cluster.json", record.dump(2) + "\n");
  return jobs;
}

std::vector<StageProgress> clusterStatus(const fs::path& run, int* tasksOut) {
  const RunInput input = readRunInput(run);  // InputError when no task has started
  int tasks = 1;
  const fs::path record = run / "slurm" / "cluster.json";
  if (fs::exists(record)) {
    try {
      tasks = nlohmann::json::parse(readFile(record)).at("tasks").get<int>();
    } catch (const nlohmann::json::exception& e) {
      throw InputError(record.string(), e.what());
    }
  }
  if (tasksOut) *tasksOut = tasks;
  const FrameSequence frames = FrameSequence::open(input.frames);
  std::vector<StageProgress> out;
  for (const auto& stage : makeStages()) {
    StageProgress p;
    p.stage = stage->name();
    const fs::path dir = run / p.stage;
    p.started = fs::exists(dir / "stage.json");
    if (!p.started) {
      out.push_back(p);
      continue;
    }
    p.complete = readStageState(dir).complete;
    std::vector<bool> done(frames.size());
    for (size_t i = 0; i < frames.size(); ++i) done[i] = fs::exists(dir / (frames.name(i) + ".npy"));
    p.done = std::count(done.begin(), done.end(), true);
    p.total = frames.size();
    p.perFrame = p.done > 0 || stage->sharding() == Stage::Sharding::PerFrame;
    if (stage->sharding() == Stage::Sharding::PerFrame && !p.complete)
      for (int t = 0; t < tasks; ++t)
        for (size_t i : Shard{t, tasks}.select(frames.size()))
          if (!done[i]) {
            p.shardsLeft.push_back(t);
            break;
          }
    out.push_back(p);
  }
  return out;
}

}  // namespace tuv
