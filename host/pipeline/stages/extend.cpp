// extend: raw UVs -> P^e (host/pipeline/extend_job.hpp).
#include "host/pipeline/extend_job.hpp"
#include "host/pipeline/stages/stages.hpp"

namespace tuv {

namespace {
class ExtendStage : public Stage {
 public:
  std::string name() const override { return "extend"; }
  // The first stage on the user's input: its masks and the tile shape everything after it.
  std::vector<std::string> keyInputs() const override { return {"input.", "tile", "extend."}; }
  Sharding sharding() const override { return Sharding::PerFrame; }
  void run(const StageContext& ctx, RunResult&) override {
    ExtendJob job = ctx.config.extend;
    job.frames = ctx.frames;
    job.iuv = ctx.rawIuv;
    job.out = ctx.dir(name());
    job.masks = ctx.masks;
    job.params.tile = ctx.config.tile;
    ctx.setRunOf(job);
    runExtendJob(job);
  }
};
}  // namespace

std::unique_ptr<Stage> makeExtendStage() { return std::make_unique<ExtendStage>(); }

}  // namespace tuv
