// The parameters of the jobs that have some of their own besides their algorithm's.
#include "host/pipeline/extend_job.hpp"
#include "host/pipeline/relocate_job.hpp"

namespace tuv {

void ExtendJob::declare(ParamTable& t) {
  params.declare(t);
  t.add("black_raw_is_spill", blackRawIsSpill,
        "drop raw UVs on pure-black pixels and extend them like uncovered pixels (alpha-matted frames zero faint "
        "edge pixels, where DensePose overshoots)");
}

void RelocateJob::declare(ParamTable& t) {
  params.declare(t);
  t.add("reference", reference, "frame (index or name) whose texture becomes T_o");
  t.add("independent", independent,
        "relate every frame to the reference frame's texture alone (frames in parallel on the devices, --shard "
        "allowed) instead of to T_o as the frames before it filled it (sequential)");
  t.add("chain", chain, "progressive: relate each frame to T_o also through its neighbour, not directly only");
  t.add("fill", fillFromOthers, "fill T_o's holes from the other frames (else as the reference frame left them)");
}

}  // namespace tuv
