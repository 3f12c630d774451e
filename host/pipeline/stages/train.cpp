// train: the generator on this run (host/pipeline/train_job.hpp), when train.enabled. Needs every
// frame's P^f; resumes from its checkpoints.
#include "host/pipeline/stages/stages.hpp"
#include "host/pipeline/train_job.hpp"

namespace tuv {

namespace {
class TrainStage : public Stage {
 public:
  std::string name() const override { return "train"; }
  std::vector<std::string> keyInputs() const override { return {"train."}; }
  bool enabled(const RunConfig& config) const override { return config.trainEnabled; }
  int version() const override { return 2; }  // 2: identity_start
  void run(const StageContext& ctx, RunResult&) override {
    TrainJob job = ctx.config.train;
    job.run = ctx.config.out;
    job.frames = ctx.frames;
    job.iuv = ctx.rawIuv;
    job.masks = ctx.masks;
    job.out = ctx.dir(name());
    ctx.setRunOf(job);
    runTrainJob(job);
  }
};

// infer: P^g for every frame from its raw IUV inside its mask (host/pipeline/infer_job.hpp), when
// infer.enabled.
class InferStage : public Stage {
 public:
  std::string name() const override { return "infer"; }
  std::vector<std::string> keyInputs() const override { return {"infer."}; }
  bool enabled(const RunConfig& config) const override { return config.inferEnabled; }
  int version() const override { return 2; }  // 2: P^g bounded by the run's masks
  Sharding sharding() const override { return Sharding::PerFrame; }
  void run(const StageContext& ctx, RunResult&) override {
    InferJob job = ctx.config.infer;
    job.model = ctx.dir("train");
    job.iuv = ctx.rawIuv;
    job.frames = ctx.frames;  // the run's masks bound P^g as they bound P^e
    job.masks = ctx.masks;
    job.out = ctx.dir(name());
    ctx.setRunOf(job);
    runInferJob(job);
  }
};
}  // namespace

std::unique_ptr<Stage> makeTrainStage() { return std::make_unique<TrainStage>(); }
std::unique_ptr<Stage> makeInferStage() { return std::make_unique<InferStage>(); }

}  // namespace tuv
