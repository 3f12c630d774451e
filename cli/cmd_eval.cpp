// tuv eval: the paper's measures for variants of a sequence (host/pipeline/eval_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/core/atlas_params.hpp"
#include "host/core/errors.hpp"
#include "host/io/video_file.hpp"
#include "host/pipeline/eval_job.hpp"

namespace tuv::cli {

Command addEvalCommand(CLI::App& root) {
  auto* app =
      addCommand(root, "eval", "the paper's measures (PSNR, SSIM, tOF, T-diff, drift, LPIPS) as a table",
                 "Measures variants of a sequence against its input frames and prints a table laid out like\n"
                 "the paper's Table 1. A variant is a UV sequence (--uv NAME=DIR, rendered from frame 0's\n"
                 "texture through those UVs, or --uv NAME=DIR,TEXTURE from one atlas such as `tuv relocate`'s\n"
                 "T_o) or frames rendered elsewhere (--renders NAME=DIR). Texel drift needs the true flow: it\n"
                 "is measured when --frames is a `tuv synth` folder's frames (or give --ground-truth).\n"
                 "LPIPS and tLP need an LPIPS model (--lpips model.onnx; docs/DEVELOPING.md shows how to export one\n"
                 "from the lpips Python package); without one they are reported as unavailable.\n"
                 "Writes OUT/eval.md, eval.json, eval.csv, and per variant OUT/NAME/render/ and frames.csv.\n"
                 "Example: tuv eval --frames seq/frames --uv raw=seq/iuv --uv optimized=opt \\\n"
                 "           --uv relocated=rel,rel/texture/texture.png --out eval");
  struct Flags {
    EvalJob job;
    ParamTable params;
    std::vector<std::string> uv, renders;
    std::string json;
  };
  auto f = std::make_shared<Flags>();
  EvalJob& job = f->job;
  app->add_option("--frames", job.frames, "the input frames (the reference every variant is measured against)")
      ->required();
  app->add_option("--uv", f->uv, "a UV variant: NAME=DIR or NAME=DIR,TEXTURE (repeatable, in table order)");
  app->add_option("--renders", f->renders, "a rendered variant: NAME=DIR of frames named like the input (repeatable)");
  app->add_option("--out", job.out, "output folder")->required();
  app->add_option("--ground-truth", job.groundTruth, "a `tuv synth` folder whose gt/flow gives texel drift");
  app->add_option("--lpips", job.lpips, "an LPIPS model (ONNX, inputs in0 and in1) for LPIPS and tLP");
  app->add_option("--video", job.video,
                  "a side-by-side .mp4: input | each UV variant (re-textured with --retexture if given)");
  app->add_option("--retexture", job.retexture, "an atlas to re-texture the UV variants with in --video (e.g. a grid)");
  declareFps(f->params, job.fps);
  declareTile(f->params, job.tile);
  job.masks.declare(f->params);
  addParamFlags(*app, f->params);
  app->add_option("--json", f->json, "also write the table's JSON here");
  addDeviceFlags(*app, job.devices);
  return {app, [f] {
            EvalJob& job = f->job;
            for (const auto& s : f->uv) job.variants.push_back(parseUvVariant(s));
            for (const auto& s : f->renders) job.variants.push_back(parseRenderVariant(s));
            const EvalReport r = runEvalJob(job);
            writeEvalOutputs(job.out, r);
            if (!f->json.empty()) writeFileAtomic(f->json, readFile(job.out / "eval.json"));
            std::printf("%s", evalMarkdown(r).c_str());
            return 0;
          }};
}

}  // namespace tuv::cli
