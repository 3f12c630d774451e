// tuv relocate: temporal relocation into one constant texture (host/pipeline/relocate_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/core/errors.hpp"
#include "host/pipeline/relocate_job.hpp"

namespace tuv::cli {

Command addRelocateCommand(CLI::App& root) {
  auto* app = addCommand(
      root, "relocate", "UVs into one constant texture T_o for the whole sequence (P^f)",
      "Temporal relocation (paper 4.3, P^f): each frame's UVs (usually `tuv optimize` output) map\n"
      "the frame into its own texture T_t. Per tile, optical flow T_t -> T_o finds where each texel\n"
      "sits in the reference texture T_o, a colour check rejects wrong flow, RGB patch matching\n"
      "(PatchMatch, pulled towards what the neighbours predict) fills the rejected texels, and\n"
      "P^f = Q(P^o). Then T_o's holes are filled from the other frames. Writes OUT/<frame>.npy,\n"
      "OUT/texture/texture.png (+ coverage.png) and OUT/stats/. Render the result with\n"
      "  tuv render --iuv OUT --texture OUT/texture/texture.png --out video.mp4");
  struct Flags {
    std::string frames, iuv, out, flow = "farneback", reference = "0", json;
    int tile = 200, margin = 16, patch = 3, search = 32, iterations = 4;
    double threshold = 30, legThreshold = 40, prior = 1, flowSmoothing = 2, smoothing = 1, referenceCheck = 0;
    bool noFill = false, png = false, independent = false, noChain = false;
    MaskFlags mask;
    DeviceFlags device;
  };
  auto f = std::make_shared<Flags>();
  app->add_option("--frames", f->frames, "folder of frames (natural order), a video, or one image")->required();
  app->add_option("--iuv", f->iuv, "folder of per-frame UVs P^o, usually `tuv optimize` output")->required();
  app->add_option("--out", f->out, "output folder")->required();
  app->add_option("--reference", f->reference, "frame (index or name) whose texture becomes T_o")
      ->capture_default_str();
  app->add_option("--flow", f->flow, "texture-to-texture optical flow: farneback (the official parameters) or dis (faster)")->capture_default_str();
  app->add_option("--colour-threshold", f->threshold,
                  "colour check: largest RGB distance (0..255) between T_t(u) and T_o(Q(u)), torso/head/arms")
      ->capture_default_str();
  app->add_option("--leg-threshold", f->legThreshold, "the same for the leg parts 7..14")->capture_default_str();
  app->add_option("--patch", f->patch, "patch matching: patch radius in frame pixels ((2r+1)^2 samples, a pixel apart)")
      ->capture_default_str()
      ->check(CLI::Range(1, 20));
  app->add_option("--search", f->search, "patch matching: first random-search radius in texels")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app->add_option("--iterations", f->iterations, "patch matching: propagation + search sweeps")
      ->capture_default_str()
      ->check(CLI::Range(0, 100));
  app->add_option("--match-prior", f->prior,
                  "patch matching: cost per squared pixel away from the position the neighbours predict")
      ->capture_default_str();
  app->add_option("--flow-smoothing", f->flowSmoothing,
                  "Gaussian sigma (frame pixels) of the average over each tile's flow; 0 = off")
      ->capture_default_str();
  app->add_option("--smoothing", f->smoothing,
                  "Gaussian sigma (frame pixels) of the average over the final correspondences; 0 = off")
      ->capture_default_str();
  app->add_option("--reference-check", f->referenceCheck,
                  "chained texels must also match T_o within this x the threshold (0: the neighbour's colours\n"
                  "alone confirm them; 1: closer to T_o over long sequences, less coherent frame to frame)")
      ->capture_default_str();
  app->add_option("--margin", f->margin, "texels around a tile's used region that the flow also sees")
      ->capture_default_str();
  app->add_flag("--no-fill", f->noFill, "leave T_o's holes as the reference frame left them (no filling from other frames)");
  app->add_flag("--independent", f->independent,
                "relate every frame to the reference frame's texture alone (frames in parallel on the devices,\n"
                "--shard allowed) instead of to T_o as the frames before it filled it (sequential)");
  app->add_flag("--no-chain", f->noChain,
                "progressive: relate each frame to T_o directly only, not also through its neighbour");
  app->add_option("--tile", f->tile, "atlas tile size N")->capture_default_str();
  app->add_flag("--png", f->png, "also write DensePose PNGs (OUT/png/<frame>_IUV.png) and where each texel's\n"
                "correspondence came from (OUT/png/<frame>_sources.png: flow green, matched blue,\n"
                "into a T_o hole yellow, unresolved red)");
  app->add_option("--json", f->json, "write a summary (per frame: texels by source, time per step; T_o coverage)");
  addMaskFlags(*app, f->mask);
  addDeviceFlags(*app, f->device);
  return {app, [f, app] {
            RelocateJob job;
            job.frames = f->frames;
            job.iuv = f->iuv;
            job.out = f->out;
            job.masks = maskOptions(f->mask);
            job.params.flow = parseFlowMethod(f->flow);
            job.params.colourThreshold = f->threshold;
            job.params.legThreshold = f->legThreshold;
            job.params.margin = f->margin;
            job.params.flowSmoothing = f->flowSmoothing;
            job.params.smoothing = f->smoothing;
            job.params.referenceCheck = f->referenceCheck;
            job.params.match.patchRadius = f->patch;
            job.params.match.searchRadius = f->search;
            job.params.match.iterations = f->iterations;
            job.params.match.priorWeight = f->prior;
            job.reference = f->reference;
            job.fillFromOthers = !f->noFill;
            job.progressive = !f->independent;
            job.chain = !f->noChain;
            job.tile = f->tile;
            job.png = f->png;
            job.devices = f->device.devices;
            job.shard = Shard::parse(f->device.shard);
            job.record = outputRecord(*app);
            if (!(f->threshold > 0) || !(f->legThreshold > 0) || f->margin < 0 || !(f->prior >= 0) || !(f->flowSmoothing >= 0) ||
                !(f->smoothing >= 0) || !(f->referenceCheck >= 0))
              throw UsageError("thresholds must be > 0; --margin, --match-prior and the smoothings >= 0");
            const RelocateReport r = runRelocateJob(job);
            size_t texels = 0, flow = 0, matched = 0, hole = 0, unresolved = 0;
            for (const auto& [name, s] : r.stats)
              texels += s.texels, flow += s.flow, matched += s.matched, hole += s.intoHole, unresolved += s.unresolved;
            if (texels > 0)
              std::printf("relocate: %zu frame(s); texels from flow %.1f %%, matched %.1f %%, into T_o holes %.1f %%, "
                          "unresolved %.1f %%\n",
                          r.stats.size(), 100.0 * flow / texels, 100.0 * matched / texels, 100.0 * hole / texels,
                          100.0 * unresolved / texels);
            if (!f->json.empty()) writeRelocateJson(f->json, r);
            return 0;
          }};
}

}  // namespace tuv::cli
