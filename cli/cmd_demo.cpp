// tuv demo: the main job on the embedded default input (see host/pipeline/demo.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/pipeline/demo.hpp"

namespace tuv::cli {

Command addDemoCommand(CLI::App& root) {
  auto* app =
      addCommand(root, "demo", "the main job on the embedded default (a synth sequence)",
                 "The main job on the embedded default: generate a `tuv synth` sequence (skirt, hair, raw\n"
                 "DensePose-like IUV with ground truth), extend the raw UVs (`tuv extend`) and optimise them\n"
                 "(`tuv optimize`) and relocate them into one texture (`tuv relocate`), then for the true, raw,\n"
                 "extended and optimised UVs extract the texture of frame 0 (relocated: T_o), render every frame\n"
                 "from it, and print coverage, foreground PSNR and texel drift. Writes OUT/input/ (the sequence),\n"
                 "OUT/truth/, OUT/raw/, OUT/extended/, OUT/optimized/, OUT/relocated/ (texture.png, render/;\n"
                 "<stage>/iuv/ holds P^e, P^o (+ loss curves), P^f (+ texture/, stats/)).");
  struct Flags {
    std::string out = "demo-out";
    int frames = 24, size = 256;
    std::string devices;
  };
  auto f = std::make_shared<Flags>();
  app->add_option("--out", f->out, "output folder")->capture_default_str();
  app->add_option("--frames", f->frames, "number of frames")->capture_default_str()->check(CLI::Range(2, 10000));
  app->add_option("--size", f->size, "frame width and height in pixels")
      ->capture_default_str()
      ->check(CLI::Range(64, 4096));
  addDeviceFlags(*app, f->devices);
  return {app, [f] {
            const DemoResult r = runDemo(f->out, f->frames, f->size, f->devices, false);
            std::printf(
                "\ndemo: %d frames of %dx%d from `tuv synth` (%s), texture from frame 0 (relocated:\n"
                "      T_o), every frame rendered from it through its own UVs; drift against the true flow (texels, N "
                "= %d)\n\n",
                f->frames, f->size, f->size, r.params.garment.c_str(), r.params.tile);
            std::printf("  %-10s %10s %14s %16s %14s\n", "UVs", "coverage", "fg PSNR mean", "fg PSNR worst",
                        "drift mean/p95");
            for (const auto& [name, q] :
                 {std::pair{"true", r.truth}, std::pair{"raw", r.raw}, std::pair{"extended", r.extended},
                  std::pair{"optimized", r.optimized}, std::pair{"relocated", r.relocated}})
              std::printf("  %-10s %9.1f %% %11.2f dB %13.2f dB %8.3f / %.3f\n", name, 100 * q.coverage, q.psnr,
                          q.worstPsnr, q.drift.mean, q.drift.p95);
            std::printf("\ndemo: outputs in %s/ (input/contact_sheet.png shows the sequence), %.1f s\n", f->out.c_str(),
                        r.seconds);
            return 0;
          }};
}

}  // namespace tuv::cli
