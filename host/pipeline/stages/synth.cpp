// synth: the generated input of `tuv run --synth` (host/pipeline/synth_job.hpp).
#include "host/pipeline/stages/stages.hpp"
#include "host/pipeline/synth_job.hpp"

namespace tuv {

namespace {
class SynthStage : public Stage {
 public:
  std::string name() const override { return "synth"; }
  bool enabled(const RunConfig& config) const override { return config.synth; }
  std::vector<std::string> keyInputs() const override { return {"synth.", "tile"}; }
  Sharding sharding() const override { return Sharding::Whole; }
  void run(const StageContext& ctx, RunResult&) override {
    SynthJob job;
    job.params = ctx.config.synthParams;
    job.params.tile = ctx.config.tile;
    job.out = ctx.dir(name());
    ctx.setRunOf(job);
    runSynth(job);
  }
};
}  // namespace

std::unique_ptr<Stage> makeSynthStage() { return std::make_unique<SynthStage>(); }

}  // namespace tuv
