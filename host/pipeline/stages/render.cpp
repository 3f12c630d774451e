// render: the product. Every frame rebuilt from T_o, and re-textured with face and hands kept
// (host/pipeline/render_job.hpp).
#include "host/pipeline/render_job.hpp"
#include "host/pipeline/stages/stages.hpp"
#include "host/texture/texture.hpp"
#include "host/viz/grid_atlas.hpp"

namespace tuv {

namespace {
class RenderStage : public Stage {
 public:
  std::string name() const override { return "render"; }
  std::vector<std::string> keyInputs() const override { return {"report.retexture", "report.fps"}; }
  std::vector<std::pair<std::string, fs::path>> keyFiles(const RunConfig& config) const override {
    return {{"retexture_file", config.retexture}};
  }
  void run(const StageContext& ctx, RunResult&) override {
    const RunConfig& cfg = ctx.config;
    fs::path retexture = cfg.retexture;
    if (retexture.empty()) {
      retexture = ctx.dir(name()) / "grid_atlas.png";
      writeTexture(retexture, gridAtlas(AtlasLayout::densePose(cfg.tile)));
    }
    RenderJob job;
    job.iuv = ctx.dir("relocate");
    job.frames = ctx.frames;
    job.masks = ctx.masks;
    job.params.background = "frames";
    job.fps = cfg.fps;
    ctx.setRunOf(job);
    job.texture = ctx.dir("relocate") / "texture" / "texture.png";
    job.out = ctx.dir(name()) / "final.mp4";
    renderSequence(job);
    job.texture = retexture;
    job.params.keepParts = parsePartList("head,hands");
    job.out = ctx.dir(name()) / "retextured.mp4";
    renderSequence(job);
  }
};
}  // namespace

std::unique_ptr<Stage> makeRenderStage() { return std::make_unique<RenderStage>(); }

}  // namespace tuv
