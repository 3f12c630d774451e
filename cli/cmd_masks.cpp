// tuv masks: each frame's person mask as the other stages use it, with a contact sheet to check
// them (host/pipeline/masks_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/pipeline/masks_job.hpp"

namespace tuv::cli {

Command addMasksCommand(CLI::App& root) {
  auto* app = addCommand(
      root, "masks", "frames + raw IUV -> the person masks the stages will use, and a contact sheet to check them",
      "Writes OUT/<frame>.png (255 = the person) and OUT/contact_sheet.png (each mask's outline over its\n"
      "frame, with the fraction of the frame it covers). The masks come from --masks, else the alpha\n"
      "channel, else a white or black backdrop, else they are estimated (--background estimate): a\n"
      "background model of the clip (the colour each pixel shows while the person is away from it; the\n"
      "camera must not move) and the DensePose support seed a graph cut per frame, so that a skirt or\n"
      "hair beyond the support is the person's and the trees behind are not. Check the sheet, then\n"
      "pass --masks OUT to the other commands (tuv run keeps its own in RUN/masks/).");
  struct Flags {
    MasksJob job;
    ParamTable params;
    std::string shard = "0/1";
  };
  auto f = std::make_shared<Flags>();
  MasksJob& job = f->job;
  app->add_option("--frames", job.frames, "folder of frames (natural order), a video, or one image")->required();
  app->add_option("--iuv", job.iuv, "folder of raw IUV maps (DensePose PNG or .npy), paired by name")->required();
  app->add_option("--out", job.out, "output folder")->required();
  job.masks.declare(f->params);
  addParamFlags(*app, f->params);
  addShardFlag(*app, f->shard);
  app->add_flag("--quiet", job.quiet, "no progress or warnings");
  return {app, [f, app] {
            f->job.shard = shardOf(*app, f->shard);
            f->job.record = outputRecord(*app);
            const MasksReport r = runMasks(f->job);
            std::printf("masks: %zu frame(s) from %s, covering %.1f %% of the frame on average (%.0f ms a frame)%s\n",
                        r.frames, r.source.c_str(), 100 * r.meanCover, 1000 * r.seconds,
                        r.large.empty() ? "" : "; some cover more than 60 %: check contact_sheet.png");
            std::printf("masks: %s\n", (f->job.out / "contact_sheet.png").string().c_str());
            return 0;
          }};
}

}  // namespace tuv::cli
