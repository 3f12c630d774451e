// optimize: P^e -> P^o on the devices (host/pipeline/optimize_job.hpp).
#include "host/pipeline/optimize_job.hpp"
#include "host/pipeline/stages/stages.hpp"

namespace tuv {

namespace {
class OptimizeStage : public Stage {
 public:
  std::string name() const override { return "optimize"; }
  std::vector<std::string> keyInputs() const override { return {"optimize."}; }
  Sharding sharding() const override { return Sharding::PerFrame; }
  void run(const StageContext& ctx, RunResult&) override {
    OptimizeJob job = ctx.config.optimize;
    job.frames = ctx.frames;
    job.iuv = ctx.dir("extend");
    job.out = ctx.dir(name());
    job.masks = ctx.masks;
    job.tile = ctx.config.tile;
    ctx.setRunOf(job);
    runOptimizeJob(job);
  }
};
}  // namespace

std::unique_ptr<Stage> makeOptimizeStage() { return std::make_unique<OptimizeStage>(); }

}  // namespace tuv
