#pragma once
// `tuv tryon`: virtual try-on. The trained generator gives coherent UVs (P^g) for the
// poses of RAW, which may come from another video; the garment and person it learnt are then
// rendered with ATLAS (T_o, or a new pattern in T_o's layout) through them. With the driving
// video's frames, the person's silhouette in them bounds G's output as in `tuv infer --frames`
// (a body part in every person pixel: the garment is drawn on the driving person's outline, a
// loose skirt there included), the parts named by keepParts (head, hands) are taken from those
// frames and the rest of each frame shows behind; without frames (or with silhouette
// "generated"), the generated part map is the mask.
//   OUT.mp4 (or OUT/ of PNGs), OUT_frames/ beside a video (host/pipeline/render_job.hpp)
//   OUT_uv/<frame>.npy        P^g of every frame (host/pipeline/infer_job.hpp); a rerun resumes
#include <string>

#include "host/pipeline/infer_job.hpp"
#include "host/pipeline/render_job.hpp"

namespace tuv {

struct TryonJob : SequenceJob {
  InferJob infer;  // the model, the poses (its iuv) and how G runs; its out is OUT_uv/
  fs::path texture, out;
  fs::path frames;  // optional: the driving video's frames (silhouette, background and keepParts)
  MaskOptions masks;
  std::string keepParts;   // parsePartList's names or numbers; needs frames
  std::string background;  // "" = frames with frames, else black
  std::string
      silhouette;  // "" = "frames" with frames (their person's outline bounds G), else "generated" (G's part map)
  double fps = 25;
};

struct TryonReport {
  JobReport infer, render;
  fs::path uv;  // the P^g folder
};
TryonReport runTryon(const TryonJob& job);

}  // namespace tuv
