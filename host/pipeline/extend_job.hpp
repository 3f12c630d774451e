#pragma once
// `tuv extend` over a sequence: each frame's raw UVs extended (host/extend/extend.hpp) on the
// CPU cores, resumable; writes OUT/<frame>.npy.
#include <map>
#include <string>

#include "host/core/files.hpp"
#include "host/extend/extend.hpp"
#include "host/io/frames.hpp"
#include "host/io/output_record.hpp"
#include "host/orchestrator/scheduler.hpp"
#include "host/pipeline/job.hpp"

namespace tuv {

struct ExtendJob : SequenceJob {
  fs::path frames, iuv, out;
  MaskOptions masks;
  fs::path labels;  // optional folder of user label maps, paired by name
  ExtendParams params;
  bool png = false;  // also write DensePose PNGs (out/png/frameK_IUV.png)
  // Raw UVs on pure-black pixels are spill (alpha-matted frames zero the colour of faint edge
  // pixels, where DensePose overshoots): drop them and extend those pixels like uncovered ones,
  // on free texels, so their black does not mix into the body's texels.
  bool blackRawIsSpill = false;

  // The stage's parameters (`tuv extend`, `extend.*`): the algorithm's and the job's own.
  void declare(ParamTable& table);
};

struct ExtendReport {
  size_t frames = 0, processed = 0, skipped = 0;
  std::map<std::string, ExtendStats> stats;  // per processed frame
  double seconds = 0;
};

ExtendReport runExtendJob(const ExtendJob& job);
void writeExtendJson(const fs::path& path, const ExtendReport& report);

}  // namespace tuv
