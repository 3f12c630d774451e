#include "host/pipeline/job.hpp"

#include <algorithm>
#include <map>

#include <nlohmann/json.hpp>

#include "host/core/errors.hpp"
#include "host/io/finished_outputs.hpp"
#include "host/runtime/memory_budget.hpp"

namespace tuv {

size_t findFrame(const FrameSequence& frames, const std::string& spec, const std::string& flag) {
  for (size_t i = 0; i < frames.size(); ++i)
    if (frames.name(i) == spec) return i;
  if (!spec.empty() && spec.find_first_not_of("0123456789") == std::string::npos) {
    const size_t i = std::stoul(spec);
    if (i < frames.size()) return i;
  }
  throw UsageError(flag + " " + spec + ": no such frame (give an index 0.." + std::to_string(frames.size() - 1) +
                   " or a name such as " + frames.name(0) + ")");
}

// A bad --devices is a usage error: say so before reading inputs or creating folders.
void checkDeviceSpec(const std::string& devices) { selectDevices(listDevices(), effectiveDeviceSpec(devices)); }

void requireFrameMemory(const std::string& job, const AtlasLayout& atlas, cv::Size frame, WorkerMemory worker,
                        size_t frames, std::vector<DeviceInfo> devices, int cpuWorkers) {
  frames = std::max<size_t>(frames, 1);
  if (devices.size() > frames) devices.resize(frames);
  cpuWorkers = static_cast<int>(std::min<size_t>(std::max(cpuWorkers, 0), frames));
  const int64_t texels = int64_t(atlas.width()) * atlas.height(), pixels = int64_t(frame.width) * frame.height;
  MemoryNeed need;
  need.job = job;
  need.cause = "--tile " + std::to_string(atlas.tile) + " and " + std::to_string(frame.width) + "x" +
               std::to_string(frame.height) + " frames";
  need.perWorker = MemoryNeed::estimate(worker.perTexel, texels, worker.perPixel, pixels);
  need.largestBuffer = uint64_t(texels) * 16;
  requireMemory(need, devices, cpuWorkers);
}

std::vector<size_t> pendingOf(const std::vector<size_t>& frames, const std::vector<fs::path>& outputs,
                              const std::function<std::vector<fs::path>(size_t)>& companions) {
  std::map<fs::path, FinishedOutputs> records;  // by folder, each read once
  std::vector<size_t> pending;
  for (size_t i : frames) {
    const fs::path folder = outputs[i].parent_path();
    const FinishedOutputs& record = records.try_emplace(folder, folder).first->second;
    if (!record.finished(outputs[i], companions ? companions(i) : std::vector<fs::path>{})) pending.push_back(i);
  }
  return pending;
}

nlohmann::json summaryJson(const std::string& command, size_t frames, const RunSummary& run) {
  return {{"command", command},     {"frames", frames},       {"processed", run.processed},
          {"skipped", run.skipped}, {"seconds", run.seconds}, {"frames_per_device", run.framesPerDevice}};
}

void writeJobJson(const fs::path& path, const std::string& command, const JobReport& report) {
  nlohmann::json j = summaryJson(command, report.frames, report.run);
  j["retired_devices"] = report.run.retired;
  std::vector<std::string> outs;
  for (const auto& o : report.outputs) outs.push_back(o.string());
  j["outputs"] = outs;
  if (!report.coverage.empty()) j["atlas_coverage"] = report.coverage;
  if (!report.video.empty()) j["video"] = report.video.string();
  writeFileAtomic(path, j.dump(2) + "\n");
}

}  // namespace tuv
