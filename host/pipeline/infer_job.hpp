#pragma once
// `tuv infer`: P^g, the trained generator's IUV for any frames, from their raw IUV
// alone (host/networks/inference.hpp: full frames, every pixel, tiled when large). With the
// frames, the person's mask (MaskOptions, as every stage takes it) is the silhouette: each pixel
// in it gets a body part, none outside; without, G's own part map is. Frames are
// spread over the devices and shards like every per-frame stage; each output is written
// atomically, so a rerun skips the frames done. With --temporal-mean R (2 by default), P^g is
// each pixel's U, V averaged over G's frames t - R .. t + R whose part there is frame t's: G runs
// on every frame anyway, and the mean steadies what jitter of its input G still follows.
//   OUT/<frame>.npy          P^g (lossless; OUT can be `tuv render` or `tuv eval`'s input)
//   OUT/generator/<frame>.npy  G's own frames, with --temporal-mean (a shard writes R past its ends)
//   OUT/png/<frame>_IUV.png  with --png
#include <string>

#include "host/io/frames.hpp"
#include "host/pipeline/job.hpp"

namespace tuv {

struct InferJob : SequenceJob {
  fs::path model, iuv, out;
  fs::path frames;           // optional: the frames of iuv, for their masks (outputs then named after them)
  MaskOptions masks;         // with frames
  int tilePixels = 1 << 18;  // output pixels per forward of G (InferenceOptions)
  int temporalMean = 2;      // P^g = temporalMean of G's frames t - R .. t + R (0: G's frames)
  bool png = false;
  void declare(ParamTable& table);
};

JobReport runInferJob(const InferJob& job);

}  // namespace tuv
