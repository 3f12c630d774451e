#pragma once
// `tuv import densepose`: a detectron2 DensePose dump (host/io/densepose_dump.hpp) as
// one full-frame raw IUV per frame, which the other stages take as --iuv. Each frame pairs with
// the dump entry whose file's stem is its name (other entries are left out); the frames give the
// sizes. Nothing is written
// until the whole dump has been read and paired.
//   OUT/<frame>.npy          I, U, V as floats (DensePose's own UVs, not 8-bit)
//   OUT/png/<frame>_IUV.png  with --png (B = I, G = U 255, R = V 255)
#include <string>
#include <vector>

#include "host/pipeline/job.hpp"

namespace tuv {

struct DensePoseImportJob : SequenceJob {
  fs::path dump, frames, out;
  std::string person = "largest";  // PersonChoice
  bool png = false;
  void declare(ParamTable& table);
};

struct DensePoseImportReport {
  size_t frames = 0;
  std::vector<std::string> empty;  // frames with no detection (or no K-th): empty IUVs
  size_t crowded = 0;              // frames with more than one detection
};
DensePoseImportReport runDensePoseImport(const DensePoseImportJob& job);

}  // namespace tuv
