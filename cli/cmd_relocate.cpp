// tuv relocate: temporal relocation into one constant texture (host/pipeline/relocate_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/pipeline/relocate_job.hpp"

namespace tuv::cli {

namespace {
void printSummary(const RelocateReport& r) {
  size_t texels = 0, flow = 0, matched = 0, hole = 0, unresolved = 0;
  for (const auto& [name, s] : r.stats)
    texels += s.texels, flow += s.flow, matched += s.matched, hole += s.intoHole, unresolved += s.unresolved;
  if (texels > 0)
    std::printf(
        "relocate: %zu frame(s); texels from flow %.1f %%, matched %.1f %%, into T_o holes %.1f %%, "
        "unresolved %.1f %%\n",
        r.stats.size(), 100.0 * flow / texels, 100.0 * matched / texels, 100.0 * hole / texels,
        100.0 * unresolved / texels);
}
}  // namespace

Command addRelocateCommand(CLI::App& root) {
  auto* app =
      addCommand(root, "relocate", "UVs into one constant texture T_o for the whole sequence (P^f)",
                 "Temporal relocation (paper 4.3, P^f): each frame's UVs (usually `tuv optimize` output) map\n"
                 "the frame into its own texture T_t. Per tile, optical flow T_t -> T_o finds where each texel\n"
                 "sits in the reference texture T_o, a colour check rejects wrong flow, RGB patch matching\n"
                 "(PatchMatch, pulled towards what the neighbours predict) fills the rejected texels, and\n"
                 "P^f = Q(P^o). Then T_o's holes are filled from the other frames. Writes OUT/<frame>.npy,\n"
                 "OUT/texture/texture.png (+ coverage.png) and OUT/stats/. Render the result with\n"
                 "  tuv render --iuv OUT --texture OUT/texture/texture.png --out video.mp4");
  struct Flags {
    RelocateJob job;
    ParamTable params;
    std::string json, shard = "0/1";
  };
  auto f = std::make_shared<Flags>();
  RelocateJob& job = f->job;
  app->add_option("--frames", job.frames, "folder of frames (natural order), a video, or one image")->required();
  app->add_option("--iuv", job.iuv, "folder of per-frame UVs P^o, usually `tuv optimize` output")->required();
  app->add_option("--out", job.out, "output folder")->required();
  declareJobFlags(f->params, job, job.tile);
  addParamFlags(*app, f->params);
  app->add_flag("--png", job.png,
                "also write DensePose PNGs (OUT/png/<frame>_IUV.png) and where each texel's\n"
                "correspondence came from (OUT/png/<frame>_sources.png: flow green, matched blue,\n"
                "into a T_o hole yellow, unresolved red)");
  app->add_option("--json", f->json, "write a summary (per frame: texels by source, time per step; T_o coverage)");
  addDeviceFlags(*app, job.devices);
  addShardFlag(*app, f->shard);
  return {app, [f, app] {
            f->job.shard = shardOf(*app, f->shard);
            f->job.record = outputRecord(*app);
            const RelocateReport r = runRelocateJob(f->job);
            printSummary(r);
            if (!f->json.empty()) writeRelocateJson(f->json, r);
            return 0;
          }};
}

}  // namespace tuv::cli
