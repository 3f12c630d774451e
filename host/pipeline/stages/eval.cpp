// eval: the paper's measures for every variant, then RUN/report/ (host/pipeline/eval_job.hpp).
#include "host/core/timing.hpp"
#include "host/pipeline/run_pipeline.hpp"
#include "host/pipeline/stages/report.hpp"
#include "host/pipeline/stages/stages.hpp"

namespace tuv {

namespace {
class EvalStage : public Stage {
 public:
  std::string name() const override { return "eval"; }
  std::vector<std::string> keyInputs() const override { return {"report."}; }
  int version() const override { return 2; }  // 2: T-diff leaves out texels the earlier frame did not see
  std::vector<std::pair<std::string, fs::path>> keyFiles(const RunConfig& config) const override {
    return {{"retexture_file", config.retexture}, {"lpips_file", config.lpips}};
  }
  void run(const StageContext& ctx, RunResult& result) override {
    const auto start = Clock::now();
    const RunConfig& cfg = ctx.config;
    EvalJob job;
    job.frames = ctx.frames;
    job.masks = ctx.masks;
    if (cfg.synth)
      job.variants.push_back({"true", ctx.dir("synth") / "gt" / "iuv", ctx.dir("synth") / "gt" / "texture.png", {}});
    job.variants.push_back({"raw", ctx.rawIuv, {}, {}});
    job.variants.push_back({"extended", ctx.dir("extend"), {}, {}});
    job.variants.push_back({"optimized", ctx.dir("optimize"), {}, {}});
    job.variants.push_back({"relocated", ctx.dir("relocate"), ctx.dir("relocate") / "texture" / "texture.png", {}});
    if (cfg.inferEnabled)  // P^g from T_o, as P^f
      job.variants.push_back({"generated", ctx.dir("infer"), ctx.dir("relocate") / "texture" / "texture.png", {}});
    job.lpips = cfg.lpips;
    job.out = ctx.dir(name());
    job.tile = cfg.tile;
    ctx.setRunOf(job);
    const EvalReport report = runEvalJob(job);
    writeEvalOutputs(job.out, report);
    writeRunReport(ctx, job.variants, report, secondsSince(start));  // before the stage counts as done
    upToDate(ctx, result);
  }
  void upToDate(const StageContext& ctx, RunResult& result) override {
    result.table = readFile(ctx.dir(name()) / "eval.md");  // what a rerun shows too
    result.report = ctx.dir("report");
  }
};
}  // namespace

std::unique_ptr<Stage> makeEvalStage() { return std::make_unique<EvalStage>(); }

}  // namespace tuv
