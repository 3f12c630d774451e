// `tuv cluster` (host/pipeline/cluster_job.hpp) without a SLURM: the shard an array task takes
// from its environment, the scripts `submit --dry-run` writes, bad flags refused before anything
// is written, and `status` on a run left half-done by one of its shards. The real SLURM runs are
// tests/cluster/slurm_local.sh (.ci/run).
#include <catch2/catch.hpp>

#include <cstdlib>

#include <unistd.h>

#include "host/core/errors.hpp"
#include "host/core/files.hpp"
#include "host/orchestrator/scheduler.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

namespace {
// Sets the SLURM array variables for the scope (empty: unset).
struct SlurmArrayEnv {
  SlurmArrayEnv(const char* id, const char* count, const char* min = nullptr, const char* step = nullptr) {
    set("SLURM_ARRAY_TASK_ID", id);
    set("SLURM_ARRAY_TASK_COUNT", count);
    set("SLURM_ARRAY_TASK_MIN", min);
    set("SLURM_ARRAY_TASK_STEP", step);
  }
  ~SlurmArrayEnv() {
    for (const char* n :
         {"SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_STEP"})
      ::unsetenv(n);
  }
  static void set(const char* name, const char* value) {
    if (value)
      ::setenv(name, value, 1);
    else
      ::unsetenv(name);
  }
};

const std::string kConfig = R"({"input": {"synth": true}, "synth": {"frames": 8, "width": 64, "height": 64},
  "tile": 16, "optimize": {"steps": 5}})";
}  // namespace

TEST_CASE("cluster: an array task's shard comes from SLURM_ARRAY_TASK_ID and _COUNT", "[cluster]") {
  {
    SlurmArrayEnv none(nullptr, nullptr);
    CHECK_FALSE(Shard::fromSlurmArray().has_value());
  }
  {
    SlurmArrayEnv env("2", "4");
    const auto s = Shard::fromSlurmArray();
    REQUIRE(s.has_value());
    CHECK(s->index == 2);
    CHECK(s->count == 4);
  }
  {
    SlurmArrayEnv env("14", "3", "10", "2");  // --array=10-14:2: tasks 10, 12, 14
    CHECK(Shard::fromSlurmArray()->index == 2);
  }
  {
    SlurmArrayEnv env("4", "4");
    CHECK_THROWS_WITH(Shard::fromSlurmArray(), Catch::Contains("give --shard"));
  }
  {
    SlurmArrayEnv env("x", "4");
    CHECK_THROWS_WITH(Shard::fromSlurmArray(), Catch::Contains("SLURM_ARRAY_TASK_ID=x"));
  }
  // A command takes it when --shard is not given, and says so; --shard wins.
  const fs::path dir = freshDir("cluster_env_shard");
  makeSynth(dir / "seq", 8, 64, 16);
  const std::string extend = "extend --frames " + (dir / "seq" / "frames").string() + " --iuv " +
                             (dir / "seq" / "iuv").string() + " --tile 16 --background alpha --out ";
  const CommandResult task =
      runTuv(extend + (dir / "e1").string() + " 2>&1", "SLURM_ARRAY_TASK_ID=1 SLURM_ARRAY_TASK_COUNT=4");
  INFO(task.output);
  REQUIRE(task.exitCode == 0);
  CHECK_THAT(task.output, Catch::Contains("shard 1/4 from SLURM_ARRAY_TASK_ID"));
  CHECK(fs::exists(dir / "e1" / "frame2.npy"));
  CHECK_FALSE(fs::exists(dir / "e1" / "frame0.npy"));
  const CommandResult given =
      runTuv(extend + (dir / "e2").string() + " --shard 0/4 2>&1", "SLURM_ARRAY_TASK_ID=1 SLURM_ARRAY_TASK_COUNT=4");
  REQUIRE(given.exitCode == 0);
  CHECK(fs::exists(dir / "e2" / "frame0.npy"));
}

TEST_CASE("tuv cluster submit --dry-run: an array for the per-frame stages, then a job for the rest", "[cluster]") {
  const fs::path dir = freshDir("cluster_dry_run");
  writeFileAtomic(dir / "run.json", kConfig);
  const CommandResult r =
      runTuv("cluster submit --config " + (dir / "run.json").string() + " --out " + (dir / "run").string() +
             " --tasks 100 --partition gpu --gpus-per-task 1 --time 1:00:00 --sbatch-arg --mem=8G --dry-run");
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  const std::string shards = readFile(dir / "run" / "slurm" / "shards.sbatch");
  const std::string finish = readFile(dir / "run" / "slurm" / "finish.sbatch");
  for (const char* line : {"#SBATCH --array=0-99", "#SBATCH --partition=gpu", "#SBATCH --gpus-per-task=1",
                           "#SBATCH --time=1:00:00", "#SBATCH --mem=8G", "TUV_CACHE_DIR=", "POCL_CACHE_DIR="})
    CHECK_THAT(shards, Catch::Contains(line));
  CHECK_THAT(shards, Catch::Contains(" run --config '" + fs::absolute(dir / "run.json").lexically_normal().string()));
  CHECK_THAT(finish, Catch::Contains("--shard 0/1"));
  CHECK_THAT(finish, !Catch::Contains("--array"));
  CHECK_THAT(r.output, Catch::Contains(shards) && Catch::Contains(finish));
  CHECK_FALSE(fs::exists(dir / "run" / "slurm" / "cluster.json"));  // nothing submitted
}

TEST_CASE("a job's kernel cache is a folder of ours no one else can write to, else a new one",
          "[cluster][reliability]") {
  // Issue 39, 1: the node cache was /tmp/tuv-kernels-<uid>, taken as it was: another user could
  // make it first and put compiled kernels there that our job would run.
  const fs::path dir = freshDir("cluster_cache");
  writeFileAtomic(dir / "run.json", kConfig);
  const fs::path nodes = dir / "node";
  fs::create_directories(nodes);
  const CommandResult r = runTuv("cluster submit --dry-run --config " + (dir / "run.json").string() + " --out " +
                                 (dir / "run").string() + " --node-cache " + nodes.string());
  REQUIRE(r.exitCode == 0);
  // The job's script up to `tuv run`, which is replaced by printing the cache it would use.
  std::string script = readFile(dir / "run" / "slurm" / "shards.sbatch");
  script = script.substr(0, script.rfind('\n', script.size() - 2) + 1) + "echo \"$TUV_CACHE_DIR\"\n";
  writeFileAtomic(dir / "job.sh", script);
  const fs::path ours = nodes / ("tuv-kernels-" + std::to_string(::getuid()));
  auto cacheOfJob = [&] {
    const CommandResult job = runShell("bash " + (dir / "job.sh").string());
    REQUIRE(job.exitCode == 0);
    const std::string out = job.output.substr(0, job.output.size() - 1);  // the last line: the cache
    return fs::path(out.substr(out.rfind('\n') + 1)).parent_path();
  };
  CHECK(cacheOfJob() == ours);  // made private
  CHECK((fs::status(ours).permissions() & fs::perms::all) == fs::perms::owner_all);
  CHECK(cacheOfJob() == ours);            // and used again
  fs::permissions(ours, fs::perms::all);  // anyone may write to it now
  // A new one for the job, removed when it ends (its name is in the job's message).
  const CommandResult job = runShell("bash " + (dir / "job.sh").string());
  CHECK_THAT(job.output, Catch::Contains("a new kernel cache for this job"));
  const std::string printed = job.output.substr(0, job.output.size() - 1);
  const fs::path fresh = fs::path(printed.substr(printed.rfind('\n') + 1)).parent_path();
  CHECK(fresh != ours);
  CHECK_FALSE(fs::exists(fresh));
  fs::remove_all(ours);
  fs::create_directories(dir / "elsewhere");
  fs::create_directory_symlink(dir / "elsewhere", ours);  // a link to a folder someone chose
  const fs::path instead = cacheOfJob();
  CHECK(instead != ours);
  CHECK(fs::is_empty(dir / "elsewhere"));
  CHECK_FALSE(fs::exists(instead));
}

TEST_CASE("tuv cluster submit: bad flags and configs are refused in one line, with nothing written",
          "[cluster][bad-input]") {
  const fs::path dir = freshDir("cluster_bad");
  writeFileAtomic(dir / "run.json", kConfig);
  writeFileAtomic(dir / "bad.json", R"({"optimize": {"steps": -3}, "input": {"synth": true}})");
  // Issue 39, 9: a finish job whose train stage would refuse its kernel.
  writeFileAtomic(dir / "even.json", R"({"input": {"synth": true}, "train": {"enabled": true, "kernel": 4}})");
  const std::string base = "cluster submit --dry-run --out " + (dir / "run").string() + " --config ";
  const std::string ok = (dir / "run.json").string();
  for (const auto& [args, why] :
       std::vector<std::pair<std::string, std::string>>{{ok + " --tasks 0", "--tasks"},
                                                        {ok + " --sbatch-arg mem=8G", "--sbatch-arg"},
                                                        {ok + " --cpus-per-task -1", "--cpus-per-task"},
                                                        {(dir / "bad.json").string(), "optimize.steps"},
                                                        {(dir / "even.json").string(), "--kernel must be odd"},
                                                        {(dir / "missing.json").string(), "missing.json"}}) {
    const CommandResult r = runTuv(base + args);
    INFO(args << ": " << r.output);
    CHECK(r.exitCode != 0);
    CHECK_THAT(r.output, Catch::Contains(why));
    CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
    CHECK_FALSE(fs::exists(dir / "run"));
  }
  // Submitting where there is no sbatch: one line, naming it.
  makeOutputFolder(dir / "empty");
  const CommandResult noSlurm =
      runTuv("cluster submit --config " + ok + " --out " + (dir / "run2").string(), "PATH=" + (dir / "empty").string());
  CHECK(noSlurm.exitCode != 0);
  CHECK_THAT(noSlurm.output, Catch::Contains("sbatch"));
}

TEST_CASE("tuv cluster status: frames done per stage, and the shards not finished", "[cluster]") {
  const fs::path dir = freshDir("cluster_status");
  writeFileAtomic(dir / "run.json", kConfig);
  const fs::path run = dir / "run";
  const CommandResult none = runTuv("cluster status " + run.string());
  CHECK(none.exitCode != 0);
  CHECK_THAT(none.output, Catch::Contains("no such run folder"));
  // Shards 0 and 2 of 4 done, as if tasks 1 and 3 had failed.
  REQUIRE(
      runTuv("cluster submit --dry-run --tasks 4 --config " + (dir / "run.json").string() + " --out " + run.string())
          .exitCode == 0);
  writeFileAtomic(run / "slurm" / "cluster.json", R"({"tasks": 4})");
  for (const char* shard : {"0/4", "2/4"})
    REQUIRE(runTuv("run --config " + (dir / "run.json").string() + " --out " + run.string() + " --shard " + shard)
                .exitCode == 0);
  const CommandResult r = runTuv("cluster status " + run.string());
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  CHECK_THAT(r.output, Catch::Contains("extend    started, not complete, 4/8 frames, shards not finished: 1 3"));
  CHECK_THAT(r.output, Catch::Contains("synth     done"));
  CHECK_THAT(r.output, Catch::Contains("eval      not started"));
  REQUIRE(runTuv("run --config " + (dir / "run.json").string() + " --out " + run.string()).exitCode == 0);
  const CommandResult done = runTuv("cluster status " + run.string());
  CHECK_THAT(done.output, Catch::Contains("extend    done, 8/8 frames") && Catch::Contains("eval      done"));
}

}  // namespace tuv::test
