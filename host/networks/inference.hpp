#pragma once
// P^g: the generator on whole raw IUV maps. G learnt at every k-th pixel
// (TrainOptions::every), so it runs on each of the k x k sub-grids of a map (offset oy, ox) apart:
// every pixel gets its own prediction, at the scale G learnt, and the sub-grids are woven back
// into the full map. A sub-grid larger than `tilePixels` runs in tiles with a halo of G's
// receptive radius, cut at the map's border as the whole map would be padded, so the tiles give
// what the whole sub-grid would (up to the rounding of a different summation path).
#include <vector>

#include "host/core/files.hpp"
#include "host/core/uvmap.hpp"
#include "host/networks/generator.hpp"
#include "host/networks/input_map.hpp"

namespace tuv {

struct InferenceOptions {
  int every = 1;
  int64_t tilePixels = int64_t(1) << 18;  // output pixels per forward, halo not counted
  int64_t inputPixels = 0;  // the most input pixels a forward may hold, halo counted (0: any): the device's memory
  UvInputMap inputMap;      // the raw U, V through it first (the model's: TrainOptions::inputMap)
};

// Pixels of the input that reach one output pixel, on each side: (kernel / 2) (2 blocks + 2).
int receptiveRadius(const GeneratorShape& shape);
// What one pixel of one item costs G at least: the activations a forward keeps for backward
// (4 per block and 4 more, each of `channels` floats). A lower bound, to refuse sizes that
// cannot fit and to size inference tiles.
int64_t generatorBytesPerPixel(const GeneratorShape& shape);

// The frames G's input holds for frame t of a sequence of `frames`, in contextOffsets order, the
// first and last repeated past the ends (as TrainingSet draws them).
std::vector<size_t> contextFrames(size_t t, size_t frames, int context);
// G's input frames for frame t: `centre` (frame t's raw IUV, as the caller read it), then its
// neighbours' from `files` (readIuv; InputError naming one of another size).
std::vector<UvMap> withNeighbours(UvMap centre, const std::vector<fs::path>& files, size_t t, int context);

// G's IUV for `raw` (the network input: its parts one-hot, its U, V through options.inputMap; U, V
// alone without GeneratorShape::partsIn; with GeneratorShape::context, `context` holds frame t's
// neighbours after it, in contextOffsets order): parts the argmax of the
// logits (0 = background, U, V = 0 there), U, V clamped to [0, 1]. With the person's `mask`
// (CV_8UC1, nonzero = person) the silhouette is the mask's: a pixel inside it gets the best of the
// 24 body parts, one outside gets none. Without, G's part map is the silhouette. A sub-grid runs
// whole when it fits both limits, else in tiles whose input fits; UsageError when none does.
UvMap generateIuv(TensorPool& pool, Generator& g, const std::vector<UvMap>& context, const InferenceOptions& options,
                  const cv::Mat& mask = cv::Mat());
// One frame, for a G without context.
UvMap generateIuv(TensorPool& pool, Generator& g, const UvMap& raw, const InferenceOptions& options,
                  const cv::Mat& mask = cv::Mat());

}  // namespace tuv
