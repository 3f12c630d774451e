#include "host/pipeline/smooth_job.hpp"

#include <algorithm>
#include <cstdio>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"
#include "host/io/finished_outputs.hpp"
#include "host/io/iuv_io.hpp"
#include "host/metrics/temporal_mean.hpp"

namespace tuv {

void SmoothJob::declare(ParamTable& t) {
  t.add("radius", radius, "average each pixel's U, V over frames t - R .. t + R where its part is frame t's",
        Range::between(1, 50));
}

std::vector<UvMap> WindowReader::window(size_t first, size_t last) {
  for (auto it = kept_.begin(); it != kept_.end();) it = it->first < first ? kept_.erase(it) : std::next(it);
  std::vector<UvMap> maps;
  for (size_t i = first; i <= last; ++i) {
    if (!kept_.count(i)) kept_[i] = readIuv(files_[i]);
    if (!maps.empty() && kept_[i].size() != maps.front().size())
      throw InputError(files_[i].string(), "is not the size of " + files_[first].filename().string());
    maps.push_back(kept_[i]);
  }
  return maps;
}

UvMap WindowReader::meanAt(size_t i, size_t radius) {
  const size_t first = i >= radius ? i - radius : 0, last = std::min(files_.size() - 1, i + radius);
  return temporalMean(window(first, last), i - first);
}

SmoothReport runSmoothJob(const SmoothJob& job) {
  const auto start = Clock::now();
  {
    SmoothJob copy = job;  // the table binds to what it declares
    ParamTable table;
    copy.declare(table);
    table.validate();
  }
  if (job.out.empty()) throw UsageError("smooth: give --out");
  const std::vector<fs::path> files = listIuvFiles(job.iuv);  // InputError for none
  makeOutputFolder(job.out);
  const FileLock writing = claimOutputFolder(job.out, job.record);
  std::vector<fs::path> outputs;
  for (const fs::path& f : files) outputs.push_back(job.out / (frameKey(f) + ".npy"));
  const std::vector<size_t> selected = job.shard.select(files.size());
  const std::vector<size_t> pending = pendingOf(selected, outputs);
  WindowReader reader(files);
  for (size_t k = 0; k < pending.size(); ++k) {
    const size_t i = pending[k];
    writeIuvNpy(outputs[i], reader.meanAt(i, static_cast<size_t>(job.radius)));
    FinishedOutputs::record(job.out, outputs[i]);
    if (!job.quiet && ((k + 1) % std::max<size_t>(1, pending.size() / 10) == 0 || k + 1 == pending.size()))
      std::fprintf(stderr, "smooth: %zu/%zu frames, ETA %s\n", k + 1, pending.size(),
                   formatDuration(secondsSince(start) / (k + 1) * (pending.size() - k - 1)).c_str());
  }
  return {selected.size(), pending.size(), secondsSince(start)};
}

}  // namespace tuv
