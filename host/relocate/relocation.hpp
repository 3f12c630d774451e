#pragma once
// Temporal relocation (paper 4.3, supplement C). Each frame's UVs P^o_t map the frame into its
// own texture T_t, and those textures do not line up over time. For every texel u of T_t the
// relocation finds where the same surface point sits in one constant texture T_o,
// T_t(u) = T_o(Q_t(u)), tile by tile so that nothing crosses a tile seam:
//   1. flow:  Q^r_t(u) = u + OF(T_t -> T_o)(u), on the tile's textures with their holes filled;
//   2. check: texels whose colour disagrees with T_o(Q^r_t(u)) are rejected;
//   3. match: rejected texels search T_o's tile for the best RGB patch (PatchMatch), near the
//             position their accepted neighbours predict;
// and P^f_t(x) = Q_t(P^o_t(x)) (composeUv). Textures are CV_32FC4 atlases (B, G, R in [0,1],
// alpha 1 = measured, 0 = hole), as denseTexture() makes them.
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "host/core/params.hpp"
#include "host/core/uvmap.hpp"

namespace tuv {

enum class FlowMethod { Dis, Farneback };
FlowMethod parseFlowMethod(const std::string& name);  // "dis" | "farneback"; throws UsageError
std::string flowMethodName(FlowMethod m);

struct PatchMatchParams {
  int patchRadius = 3;     // patches of (2r + 1)^2 texels
  int searchRadius = 32;   // random search starts this many texels around the current match
  int iterations = 4;      // propagation + random search sweeps
  double priorWeight = 1;  // cost per squared pixel away from the predicted position (0..255 colour units^2)
};

struct RelocateParams {
  // Measured on `tuv demo`'s sequence (P^o drift 4.39 texels): Farneback 2.11 / DIS 2.34 texels.
  FlowMethod flow = FlowMethod::Farneback;
  // Colour check: largest L2 distance of B, G, R (0..255) between T_t(u) and T_o(Q(u)); the
  // official code's 30 for torso, head and arms, 40 for the legs (which fold and shade more).
  double colourThreshold = 30;
  double legThreshold = 40;
  // Chained texels are confirmed by the neighbour's colours; with referenceCheck > 0 they must
  // also agree with T_o within referenceCheck x the threshold. Measured (P^o -> P^f, demo
  // skirt, 60 frames): 0: drift 4.63 -> 2.32 texels, PSNR 14.87 -> 15.94 dB; 1: 2.69, 17.22 dB.
  // Checking against T_o keeps long sequences nearer the reference; the neighbour alone keeps
  // consecutive frames together, the relocation's purpose.
  double referenceCheck = 0;
  int margin = 16;           // texels around a tile's used region that the flow also sees
  double flowSmoothing = 2;  // Gaussian sigma, in the frame's pixels, of the average over each tile's flow
  double smoothing = 1;      // the same for the final Q (after the check and the matching)
  PatchMatchParams match;
  double thresholdFor(int part) const { return part >= 7 && part <= 14 ? legThreshold : colourThreshold; }
  // The parameters users set (`tuv relocate`, `relocate.*`).
  void declare(ParamTable& table);
};

// Where each texel's correspondence came from.
enum class TexelSource : uint8_t {
  None = 0,        // not in T_t (or rejected and not yet matched)
  Flow = 1,        // optical flow, colour confirmed
  Matched = 2,     // patch matching
  IntoHole = 3,    // flow into a texel T_o never saw: nothing to check; this frame fills T_o there
  Unresolved = 4,  // neither: the position its neighbours predict
};

struct Correspondence {
  cv::Mat q;       // CV_32FC2, atlas size: T_o position (atlas texel x, y) of each texel of T_t
  cv::Mat source;  // CV_8UC1 TexelSource
  static Correspondence identity(cv::Size atlas, const cv::Mat& texture);  // Q(u) = u where T_t has colour
};

// The sources as a picture over the atlas: flow green, matched blue, into a T_o hole yellow,
// unresolved red, no texel black.
cv::Mat sourcesPicture(const Correspondence& c);

struct RelocateStats {
  size_t texels = 0, flow = 0, matched = 0, intoHole = 0, unresolved = 0;
  double textureSeconds = 0, flowSeconds = 0, checkSeconds = 0, matchSeconds = 0, composeSeconds = 0;
  void count(const Correspondence& c);
};

// How many texels one pixel of the frame spans, per part (index = part; 1 where the part is
// absent or the frame is finer than the atlas): the median distance in texels between the UVs of
// neighbouring pixels. Flow, colour check and patches work at this scale, the frame's own
// resolution: finer, the textures only hold interpolation between pixels.
std::vector<float> texelsPerPixel(const UvMap& uv, const AtlasLayout& atlas);

// Dense flow from grey image a to b (b(y + f.y, x + f.x) ~ a(y, x)), CV_32FC2.
cv::Mat computeFlow(const cv::Mat& grey8A, const cv::Mat& grey8B, FlowMethod method);

// Step 1 for one tile: Q^r over the texels of T_t in `tile` (unchecked: source Flow).
// `scale` is the tile's texels per pixel.
void flowTile(const cv::Mat& textureT, const cv::Mat& textureO, const cv::Rect& tile, const RelocateParams& params,
              float scale, Correspondence& c);
// Step 2: Flow texels whose colour differs from T_o(Q) by more than `threshold` become None;
// those that land where T_o has no colour become IntoHole; outside the tile -> None. Colours
// are compared blurred over a pixel's footprint (`scale` texels), so that where a frame's
// pixels happened to sample a stripe does not count as a mismatch.
void checkColours(const cv::Mat& textureT, const cv::Mat& textureO, const cv::Rect& tile, double threshold, float scale,
                  Correspondence& c);
// Step 3: None texels of T_t in `tile` get the best patch of T_o's tile (Matched, when its RMS
// colour distance is within `threshold`) or the predicted position (Unresolved). Patches are
// sampled every `scale` texels (a patch spans (2r + 1)^2 of the frame's pixels). Deterministic.
void matchPatches(const cv::Mat& textureT, const cv::Mat& textureO, const cv::Rect& tile, double threshold,
                  const PatchMatchParams& params, float scale, uint64_t seed, Correspondence& c);

// A neighbouring frame already relocated, to chain through (T_o -> T_n -> T_t): consecutive
// textures differ little, so the flow between them errs less than the flow to T_o, and its
// error does not change from frame to frame the way a new flow to T_o does.
struct ChainLink {
  cv::Mat texture;  // T_n, CV_32FC4 atlas
  cv::Mat q;        // Q_n: CV_32FC4 atlas, (x, y) = T_o position of T_n's texel, alpha 1 = known
};

// Steps 1-3 over every tile T_t uses (tiles in parallel), with the time of each step; `scales`
// from texelsPerPixel() of T_t's UVs. With `via`, step 1 also chains through the neighbour
// (Q = Q_n(Q'), Q' confirmed by T_n's colours, see referenceCheck) and each texel takes, in
// this order of preference, the chained Q, the direct Q confirmed, the direct Q into a hole.
Correspondence relocate(const cv::Mat& textureT, const cv::Mat& textureO, const AtlasLayout& atlas,
                        const RelocateParams& params, const std::vector<float>& scales, RelocateStats* stats = nullptr,
                        const ChainLink* via = nullptr);

// P^f(x) = Q(P^o(x)), Q interpolated bilinearly between the texels around P^o(x) that have a
// correspondence; the part stays. UVs stay inside [0, 1].
UvMap composeUv(const UvMap& po, const Correspondence& c, const AtlasLayout& atlas);

}  // namespace tuv
