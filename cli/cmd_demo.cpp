// tuv demo: the main job on an embedded default input (see host/pipeline/demo.hpp).
#include <cmath>
#include <cstdio>

#include "cli/commands.hpp"
#include "host/pipeline/demo.hpp"

namespace tuv::cli {

Command addDemoCommand(CLI::App& root) {
  auto* app = root.add_subcommand(
      "demo",
      "Generate a small synthetic sequence (a swaying figure textured from a patterned atlas), then\n"
      "extract the texture from frame 0 and render every frame from it, printing each rebuilt\n"
      "frame's foreground PSNR. Writes OUT/input/, OUT/texture.png, OUT/render.mp4 (+ _frames/).");
  struct Flags {
    std::string out = "demo-out";
    int frames = 24, size = 256;
    DeviceFlags device;
  };
  auto f = std::make_shared<Flags>();
  app->add_option("--out", f->out, "output folder")->capture_default_str();
  app->add_option("--frames", f->frames, "number of frames")->capture_default_str()->check(CLI::Range(1, 10000));
  app->add_option("--size", f->size, "frame width and height in pixels")->capture_default_str()->check(CLI::Range(32, 4096));
  addDeviceFlags(*app, f->device, false);
  return {app, [f] {
            const DemoResult r = runDemo(f->out, f->frames, f->size, f->device.devices, false);
            double sum = 0, worst = INFINITY;
            for (double p : r.psnr) {
              sum += p;
              worst = std::min(worst, p);
            }
            std::printf("demo: %d frames of %dx%d, texture from frame 0 covers %.1f %% of the atlas\n", f->frames,
                        f->size, f->size, 100 * r.textureCoverage);
            std::printf("demo: rebuilt-frame foreground PSNR: mean %.2f dB, worst %.2f dB (frame 0: %.2f dB)\n",
                        sum / r.psnr.size(), worst, r.psnr[0]);
            std::printf("demo: outputs in %s/ (render.mp4, render_frames/, texture.png), %.1f s\n", f->out.c_str(),
                        r.seconds);
            return 0;
          }};
}

}  // namespace tuv::cli
