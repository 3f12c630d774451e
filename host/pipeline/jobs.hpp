#pragma once
// Sequence-level runs of the per-frame stages: the inputs paired by name, this shard's frames,
// the frames whose outputs exist skipped, the rest spread over the devices, outputs written
// atomically. The CLI fills these structs from flags; `tuv demo` and the tests call them too.
#include <map>
#include <string>
#include <vector>

#include "host/io/frames.hpp"
#include "host/orchestrator/scheduler.hpp"
#include "host/texture/render.hpp"
#include "host/texture/texture.hpp"

namespace tuv {

struct JobReport {
  size_t frames = 0;     // frames in this shard
  RunSummary run;        // what the scheduler did
  std::vector<fs::path> outputs;
  std::map<std::string, double> coverage;  // texture jobs: per frame, fraction of atlas texels filled
  fs::path video;        // render jobs with an .mp4 output
};

struct TextureJob {
  fs::path frames, iuv, out;
  MaskOptions masks;
  TextureParams params;
  std::string frame;  // "" = an atlas per frame into the folder `out`; else one frame (index or name)
  std::string devices;
  Shard shard;
  bool quiet = false;
};
JobReport runTextureJob(const TextureJob& job);

struct RenderJob {
  fs::path iuv, texture, out;
  fs::path frames;  // optional: background and --keep-parts
  MaskOptions masks;
  RenderParams params;
  int tile = 0;  // 0 = from the texture's size; otherwise it must agree
  double fps = 25;
  std::string devices;
  Shard shard;
  bool quiet = false;
};
JobReport renderSequence(const RenderJob& job);

// Which frame `spec` names: an index into the sequence or a frame name; a UsageError names `flag`.
size_t findFrame(const FrameSequence& frames, const std::string& spec, const std::string& flag = "--frame");

// A JSON summary (--json) of a job, written atomically.
void writeJobJson(const fs::path& path, const std::string& command, const JobReport& report);

}  // namespace tuv
