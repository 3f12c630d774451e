#pragma once
// `tuv relocate` over a sequence (paper 4.3; the per-frame work is host/relocate/relocation.hpp).
// T_o starts as the reference frame's texture. Every frame's texture T_t is related to it and
// its UVs composed, P^f_t = Q_t(P^o_t), resumable (see RelocateJob::independent for the order):
//   OUT/<frame>.npy          P^f_t (lossless; OUT can be the next stage's --iuv)
//   OUT/stats/<frame>.json   texels from flow / matching / into T_o holes / unresolved, timings
// T_o's holes are filled from the other frames (nearest in time to the reference first, each
// frame's colours splatted through its P^f), and once every frame is done
//   OUT/texture/texture.png  T_o (BGRA; alpha 255 measured, 128 interpolated)
//   OUT/texture/coverage.png 255 = seen in the reference frame, 128 = filled from another frame
//   OUT/stats/frames.csv     one row per frame
#include <map>
#include <string>

#include "host/io/frames.hpp"
#include "host/io/output_record.hpp"
#include "host/orchestrator/scheduler.hpp"
#include "host/pipeline/job.hpp"
#include "host/relocate/relocation.hpp"

namespace tuv {

struct RelocateJob : SequenceJob {
  fs::path frames, iuv, out;  // iuv: P^o, usually `tuv optimize` output
  MaskOptions masks;
  RelocateParams params;
  int tile = 200;
  std::string reference = "0";  // index or name of the frame whose texture is T_o
  bool fillFromOthers = true;   // fill T_o's holes from the other frames
  // Progressive: frames in order of distance from the reference, each related to T_o as the
  // frames before it have filled it (so regions the reference never saw still match from frame
  // to frame); sequential, tiles in parallel. Independent: every frame against the reference
  // frame's texture alone, frames in parallel on the devices, --shard allowed.
  bool independent = false;
  bool chain = true;  // progressive only: also chain through the neighbour nearer the reference
  bool png = false;   // also OUT/png/<frame>_IUV.png and <frame>_sources.png (sourcesPicture)

  // The stage's parameters (`tuv relocate`, `relocate.*`): the algorithm's and the order's.
  void declare(ParamTable& table);
};

struct RelocateReport {
  size_t frames = 0;
  RunSummary run;
  std::map<std::string, RelocateStats> stats;  // every frame whose stats are on disk
  bool textureWritten = false;                 // false while frames from other shards are missing
  fs::path texture;
  // Of the texels the P^f sequence looks up: the fraction that hold colour measured in the
  // reference frame alone, and after filling from the other frames.
  double coverageBefore = 0, coverageAfter = 0;
};

RelocateReport runRelocateJob(const RelocateJob& job);
void writeRelocateJson(const fs::path& path, const RelocateReport& report);

}  // namespace tuv
