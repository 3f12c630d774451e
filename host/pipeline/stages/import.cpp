// import: raw IUV from input.densepose, a detectron2 DensePose dump (host/pipeline/import_job.hpp).
#include "host/pipeline/import_job.hpp"
#include "host/pipeline/stages/stages.hpp"

namespace tuv {

namespace {
class ImportStage : public Stage {
 public:
  std::string name() const override { return "import"; }
  bool enabled(const RunConfig& config) const override { return !config.densepose.empty(); }
  std::vector<std::string> keyInputs() const override { return {"input.densepose", "import."}; }
  std::vector<std::pair<std::string, fs::path>> keyFiles(const RunConfig& config) const override {
    return {{"densepose", config.densepose}};
  }
  Sharding sharding() const override { return Sharding::Whole; }
  void run(const StageContext& ctx, RunResult&) override {
    DensePoseImportJob job = ctx.config.densePoseImport;
    job.dump = ctx.config.densepose;
    job.frames = ctx.frames;
    job.out = ctx.dir(name());
    ctx.setRunOf(job);
    job.shard = {};  // whole: every shard's frames need their IUV
    runDensePoseImport(job);
  }
};
}  // namespace

std::unique_ptr<Stage> makeImportStage() { return std::make_unique<ImportStage>(); }

}  // namespace tuv
