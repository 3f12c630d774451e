#pragma once
// `tuv eval`: the paper's measures for one or more variants of a sequence (raw, extended,
// optimized, relocated, ...), laid out like the paper's Table 1. A variant is either a UV
// sequence, rendered from one texture (given, or frame 0's texture through those UVs with its
// holes filled), or a folder of frames rendered elsewhere. Measured against the input frames:
//   coverage   fraction of the mask with a UV (UV variants)
//   PSNR fg    foreground PSNR over the mask (dB)        PSNR  full frame (dB)
//   SSIM       full frame                                 tOF   TecoGAN's, pixels
//   T-diff     the paper's, through the UV maps (UV variants; mean per foreground pixel)
//   drift      texel drift against the true flow (when the frames come from `tuv synth`)
//   LPIPS, tLP only with a user-supplied LPIPS model (ONNX); otherwise reported as unavailable.
// A UV variant's renders show the input frame outside the mask and black inside it where there
// is no UV. Renders go to OUT/<variant>/render/; the table to OUT/eval.{md,json,csv}, per frame to
// OUT/<variant>/frames.csv.
#include <optional>
#include <string>
#include <vector>

#include "host/io/frames.hpp"
#include "host/metrics/metrics.hpp"
#include "host/pipeline/job.hpp"

namespace tuv {

struct EvalVariant {
  std::string name;
  fs::path iuv;      // a UV sequence ...
  fs::path texture;  // ... rendered from this atlas (empty: frame 0's texture through the UVs)
  fs::path renders;  // or frames rendered elsewhere (named like the input frames)
};
// "NAME=DIR" or "NAME=DIR,TEXTURE" (a UV variant), for --uv; "NAME=DIR" for --renders.
EvalVariant parseUvVariant(const std::string& spec);
EvalVariant parseRenderVariant(const std::string& spec);

struct EvalJob : SequenceJob {
  fs::path frames;
  MaskOptions masks;
  std::vector<EvalVariant> variants;
  fs::path groundTruth;  // a `tuv synth` folder for drift; empty: found beside --frames if there
  fs::path lpips;        // ONNX LPIPS model; empty = LPIPS and tLP unavailable
  fs::path out;
  // A side-by-side video (input | each UV variant re-textured with `retexture`, e.g. a grid
  // atlas, or through its own texture without one), and its middle frame as a PNG beside it.
  fs::path video, retexture;
  double fps = 25;
  int tile = 200;
};

struct VariantMetrics {
  std::string name;
  size_t frames = 0;
  std::optional<double> coverage, tdiff, lpips, tlp;
  double psnrForeground = 0, psnr = 0, ssim = 0, tof = 0;
  std::optional<DriftStats> drift;
  double seconds = 0;
};

struct EvalReport {
  std::vector<VariantMetrics> rows;
  bool lpipsAvailable = false;
};

EvalReport runEvalJob(const EvalJob& job);
std::string evalMarkdown(const EvalReport& report);                    // the table, for people
void writeEvalOutputs(const fs::path& out, const EvalReport& report);  // eval.md, eval.json, eval.csv
// (both in eval_outputs.cpp, from one table of the metrics)

}  // namespace tuv
