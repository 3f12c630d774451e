#pragma once
// What every sequence job shares. A job is one command's work over a sequence (`tuv extend`,
// `tuv optimize`, ...): the inputs paired by name, this shard's frames, the frames whose outputs
// exist skipped, the rest spread over the devices or cores, outputs written atomically. The CLI
// fills a job from flags; `tuv run`'s stages, `tuv demo` and the tests fill them too.
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "host/core/atlas_params.hpp"
#include "host/core/uvmap.hpp"
#include "host/io/frames.hpp"
#include "host/io/output_record.hpp"
#include "host/orchestrator/scheduler.hpp"
#include "host/runtime/opencl.hpp"

namespace tuv {

// Where a job runs and how it reports: the same for every job.
struct SequenceJob {
  std::string devices;  // OpenCL devices (`tuv devices`); "" = $TUV_DEVICES, else all
  Shard shard;          // this process's block of frames (--shard i/N)
  OutputRecord record;  // the flags that made OUT (the CLI fills it; empty: no record kept)
  bool quiet = false;   // no progress lines
};

struct JobReport {
  size_t frames = 0;  // frames in this shard
  RunSummary run;     // what the scheduler did
  std::vector<fs::path> outputs;
  std::map<std::string, double> coverage;  // texture jobs: per frame, fraction of atlas texels filled
  fs::path video;                          // render jobs with an .mp4 output
};

// Which frame `spec` names: an index into the sequence or a frame name; a UsageError names `flag`.
size_t findFrame(const FrameSequence& frames, const std::string& spec, const std::string& flag = "--frame");

// What a command's flags set on a job: the stage's own parameters (Job::declare), the atlas tile
// and the masks.
template <class Job>
void declareJobFlags(ParamTable& table, Job& job, int& tile) {
  job.declare(table);
  declareTile(table, tile);
  job.masks.declare(table);
}
// The same values checked, for a job filled in code rather than from flags: UsageError naming
// the parameter. `tileOf` gives the job's tile.
template <class Job, class TileOf>
void validateJob(const Job& job, TileOf tileOf) {
  Job copy = job;  // the table binds to what it declares
  ParamTable table;
  declareJobFlags(table, copy, tileOf(copy));
  table.validate();
}

// A bad --devices is a usage error: say so before reading inputs or creating folders.
void checkDeviceSpec(const std::string& devices);

// What one worker of a job holds at once, in bytes per atlas texel and per frame pixel: its peak
// resident memory measured on PoCL (2 frames, tiles 256 and 1024, frames 128² and 512²), rounded
// up. Each job's constant gives the measurement beside it.
struct WorkerMemory {
  double perTexel, perPixel;
};

// Refuses, before anything is written, a job whose workers would not fit in memory
// (host/runtime/memory_budget.hpp): each holds `worker` for `atlas` and a `frame`-sized frame,
// its largest buffer a float4 atlas. The workers: one per device of `devices`, plus
// `cpuWorkers`, and no more than `frames` (a worker takes one frame at a time).
void requireFrameMemory(const std::string& job, const AtlasLayout& atlas, cv::Size frame, WorkerMemory worker,
                        size_t frames, std::vector<DeviceInfo> devices, int cpuWorkers = 0);

// The frames of `frames` whose output is not finished (host/io/finished_outputs.hpp): never
// written, damaged since, or written without a record.
// `companions(i)`, when given, lists the other files frame i must have (what --png adds).
std::vector<size_t> pendingOf(const std::vector<size_t>& frames, const std::vector<fs::path>& outputs,
                              const std::function<std::vector<fs::path>(size_t)>& companions = {});

// What every --json summary starts with: the command, its frames, what the scheduler did.
nlohmann::json summaryJson(const std::string& command, size_t frames, const RunSummary& run);
// A JSON summary (--json) of a texture or render job, written atomically.
void writeJobJson(const fs::path& path, const std::string& command, const JobReport& report);

}  // namespace tuv
