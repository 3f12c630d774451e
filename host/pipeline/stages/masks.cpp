// masks: the person mask of every input frame (host/pipeline/masks_job.hpp), kept in RUN/masks/
// for every stage after it: estimated ones are made once, and people can check them there.
#include <cstdio>

#include "host/pipeline/masks_job.hpp"
#include "host/pipeline/stages/stages.hpp"

namespace tuv {

namespace {
class MasksStage : public Stage {
 public:
  std::string name() const override { return "masks"; }
  std::vector<std::string> keyInputs() const override { return {"input."}; }
  Sharding sharding() const override { return Sharding::Whole; }
  void run(const StageContext& ctx, RunResult&) override {
    MasksJob job;
    job.frames = ctx.frames;
    job.iuv = ctx.rawIuv;
    job.masks = ctx.inputMasks;
    job.out = ctx.dir(name());
    ctx.setRunOf(job);
    job.shard = {};  // whole: every shard's frames need their masks
    const MasksReport r = runMasks(job);
    if (!ctx.config.quiet)
      std::fprintf(stderr, "masks: %zu frames from %s, covering %.1f %% of the frame on average%s\n", r.frames,
                   r.source.c_str(), 100 * r.meanCover,
                   r.large.empty() ? "" : " (some over 60 %: check RUN/masks/contact_sheet.png)");
  }
};
}  // namespace

std::unique_ptr<Stage> makeMasksStage() { return std::make_unique<MasksStage>(); }

}  // namespace tuv
