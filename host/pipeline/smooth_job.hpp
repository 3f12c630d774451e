#pragma once
// `tuv smooth`: the trivial temporal baseline of the raw IUV (host/metrics/temporal_mean.hpp),
// each frame's U, V averaged with its neighbours' where the part is the same, for tuv eval to
// set beside P^g. Writes OUT/<frame>.npy; resumable and sharded like the other per-frame jobs.
#include <map>
#include <vector>

#include "host/core/uvmap.hpp"
#include "host/pipeline/job.hpp"

namespace tuv {

// The maps of frames [first, last] of `files`, read once each as the window slides forward
// (InputError naming a file of another size).
class WindowReader {
 public:
  explicit WindowReader(const std::vector<fs::path>& files) : files_(files) {}
  std::vector<UvMap> window(size_t first, size_t last);
  // temporalMean of frame i over frames i - radius .. i + radius, clipped at the ends.
  UvMap meanAt(size_t i, size_t radius);

 private:
  const std::vector<fs::path>& files_;
  std::map<size_t, UvMap> kept_;
};

struct SmoothJob : SequenceJob {
  fs::path iuv, out;
  int radius = 2;  // the frames t - radius .. t + radius (clipped at the ends of the sequence)
  void declare(ParamTable& table);
};

struct SmoothReport {
  size_t frames = 0, made = 0;  // this shard's frames, and those made now (the others were there)
  double seconds = 0;
};

SmoothReport runSmoothJob(const SmoothJob& job);

}  // namespace tuv
