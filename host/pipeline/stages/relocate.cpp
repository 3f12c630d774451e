// relocate: P^o -> P^f and T_o (host/pipeline/relocate_job.hpp). Needs every frame.
#include "host/pipeline/relocate_job.hpp"
#include "host/pipeline/stages/stages.hpp"

namespace tuv {

namespace {
class RelocateStage : public Stage {
 public:
  std::string name() const override { return "relocate"; }
  std::vector<std::string> keyInputs() const override { return {"relocate."}; }
  void run(const StageContext& ctx, RunResult&) override {
    RelocateJob job = ctx.config.relocate;
    job.frames = ctx.frames;
    job.iuv = ctx.dir("optimize");
    job.out = ctx.dir(name());
    job.masks = ctx.masks;
    job.tile = ctx.config.tile;
    ctx.setRunOf(job);
    runRelocateJob(job);
  }
};
}  // namespace

std::unique_ptr<Stage> makeRelocateStage() { return std::make_unique<RelocateStage>(); }

}  // namespace tuv
