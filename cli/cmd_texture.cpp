// tuv texture: frames + IUV -> texture atlas per frame, or one atlas from a chosen frame.
#include "cli/commands.hpp"
#include "host/pipeline/render_job.hpp"
#include "host/pipeline/texture_job.hpp"

namespace tuv::cli {

Command addTextureCommand(CLI::App& root) {
  auto* app = addCommand(
      root, "texture", "frames + IUV -> texture atlases (alpha = hole mask)",
      "Extract texture atlases: splat each frame through its UV map into the atlas (DensePose\n"
      "layout: 24 tiles of N x N, 6 rows x 4 columns, column-major). Writes 8-bit BGRA PNGs whose\n"
      "alpha is the hole mask (255 = filled, 0 = hole); outputs are named after the frames.");
  struct Flags {
    std::string frames, iuv, out, frame, sampling = "bilinear", json;
    int tile = 200;
    bool compat = false, fill = false;
    MaskFlags mask;
    DeviceFlags device;
  };
  auto f = std::make_shared<Flags>();
  app->add_option("--frames", f->frames, "folder of frames (natural order), a video, or one image")->required();
  app->add_option("--iuv", f->iuv, "folder (or one file) of IUV maps, DensePose PNG or .npy, paired by name")
      ->required();
  app->add_option("--out", f->out, "output folder; a .png file with --frame")->required();
  app->add_option("--frame", f->frame, "only this frame (index or name), e.g. the reference texture");
  app->add_option("--tile", f->tile, "atlas tile size N (the atlas is 4N wide, 6N tall)")
      ->capture_default_str()
      ->check(CLI::Range(2, 4096));
  app->add_option("--sampling", f->sampling, "bilinear (normalised bilinear splat) or nearest")->capture_default_str();
  app->add_flag("--compat", f->compat, "the official code's conventions: truncated texel index, last pixel wins, UVs outside the mask kept");
  app->add_flag("--fill-holes", f->fill,
                "fill the holes between splatted texels (push-pull, inside each tile; alpha 128 marks them), "
                "so that other frames' UVs find colour when rendering from this atlas");
  app->add_option("--json", f->json, "write a summary (outputs, per-frame atlas coverage) to this file");
  addMaskFlags(*app, f->mask);
  addDeviceFlags(*app, f->device);
  return {app, [f] {
            TextureJob job;
            job.frames = f->frames;
            job.iuv = f->iuv;
            job.out = f->out;
            job.frame = f->frame;
            job.masks = maskOptions(f->mask);
            job.params.atlas = AtlasLayout::densePose(f->tile);
            job.params.sampling = samplingFrom(f->sampling, f->compat);
            job.params.dropOutsideMask = !f->compat;
            job.params.fillHoles = f->fill;
            job.devices = f->device.devices;
            job.shard = Shard::parse(f->device.shard);
            const JobReport report = runTextureJob(job);
            if (!f->json.empty()) writeJobJson(f->json, "texture", report);
            return 0;
          }};
}

}  // namespace tuv::cli
