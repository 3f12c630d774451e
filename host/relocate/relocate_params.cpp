#include "host/relocate/relocation.hpp"

namespace tuv {

void RelocateParams::declare(ParamTable& t) {
  t.addChoice(
      "flow", flow, "texture-to-texture optical flow: farneback (the official parameters) or dis (faster)",
      std::vector<std::pair<std::string, FlowMethod>>{{"farneback", FlowMethod::Farneback}, {"dis", FlowMethod::Dis}});
  // 442 = the largest distance between two colours, |(255, 255, 255)|.
  t.add("colour_threshold", colourThreshold,
        "colour check: largest RGB distance (0..255) between T_t(u) and T_o(Q(u)), torso/head/arms", {0, 442, true});
  t.add("leg_threshold", legThreshold, "the same for the leg parts 7..14", {0, 442, true});
  t.add("reference_check", referenceCheck,
        "chained texels must also match T_o within this x the threshold (0: the neighbour's colours alone "
        "confirm them; 1: closer to T_o over long sequences, less coherent frame to frame)",
        Range::between(0, 100));
  // The smoothings cost time in proportion to sigma squared: 50 pixels is already a blur of the
  // whole of a 256 x 256 frame.
  t.add("smoothing", smoothing, "Gaussian sigma (frame pixels) of the average over the final correspondences; 0 = off",
        Range::between(0, 50));
  t.add("flow_smoothing", flowSmoothing, "Gaussian sigma (frame pixels) of the average over each tile's flow; 0 = off",
        Range::between(0, 50));
  t.add("margin", margin, "texels around a tile's used region that the flow also sees", Range::between(0, 1000));
  t.add("patch", match.patchRadius, "patch matching: patch radius in frame pixels ((2r+1)^2 samples, a pixel apart)",
        Range::between(1, 20));
  t.add("search", match.searchRadius, "patch matching: first random-search radius in texels", Range::between(1, 1000));
  t.add("iterations", match.iterations, "patch matching: propagation + search sweeps", Range::between(0, 100));
  t.add("match_prior", match.priorWeight,
        "patch matching: cost per squared pixel away from the position the neighbours predict", Range::between(0, 1e6));
}

}  // namespace tuv
