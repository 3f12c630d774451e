#include "host/networks/inference.hpp"

#include <algorithm>
#include <cmath>

#include "host/core/errors.hpp"
#include "host/io/iuv_io.hpp"

namespace tuv {

namespace {

struct Grid {
  int oy, ox, every, h, w;  // sub-grid pixel (y, x) is map pixel (oy + y every, ox + x every)
};

// Rows [y0, y1) x columns [x0, x1) of the sub-grid as G's input, 1 x 27 x h x w a frame (1 x 2 x
// h x w, U, V alone, without `partsIn`), the frames' stacked.
HostTensor inputOf(const std::vector<UvMap>& frames, const Grid& g, bool partsIn, int y0, int y1, int x0, int x1) {
  const int h = y1 - y0, w = x1 - x0, parts = partsIn ? kPartClasses : 0;
  const size_t plane = size_t(h) * w, channels = size_t(parts + 2);
  HostTensor t{{1, int64_t(channels * frames.size()), h, w},
               std::vector<float>(plane * channels * frames.size(), 0.0f)};
  for (size_t f = 0; f < frames.size(); ++f) {
    float* at = t.data.data() + f * channels * plane;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const int my = g.oy + (y0 + y) * g.every, mx = g.ox + (x0 + x) * g.every;
        const size_t p = size_t(y) * w + x;
        const int part = frames[f].part.at<uint8_t>(my, mx);
        if (part < parts) at[size_t(part) * plane + p] = 1;
        const cv::Vec2f uv = frames[f].uv.at<cv::Vec2f>(my, mx);
        at[parts * plane + p] = uv[0];
        at[(parts + 1) * plane + p] = uv[1];
      }
  }
  return t;
}

// G's output for the input rows [iy0, iy1) x [ix0, ix1) written to the map where the sub-grid's
// rows [y0, y1) x [x0, x1) fall.
void writeOutput(const std::vector<float>& out, const Grid& g, int iy0, int iy1, int ix0, int ix1, int y0, int y1,
                 int x0, int x1, const cv::Mat& mask, UvMap& map) {
  const int w = ix1 - ix0;
  const size_t plane = size_t(iy1 - iy0) * w;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      const size_t p = size_t(y - iy0) * w + (x - ix0);
      const int my = g.oy + y * g.every, mx = g.ox + x * g.every;
      // Without a mask, the best of all logits (0: background); with one, the best body part
      // inside it and background outside.
      const int first = mask.empty() ? 0 : mask.at<uint8_t>(my, mx) != 0 ? 1 : -1;
      int best = std::max(first, 0);
      for (int c = best + 1; first >= 0 && c < kPartClasses; ++c)
        if (out[c * plane + p] > out[best * plane + p]) best = c;
      map.part.at<uint8_t>(my, mx) = static_cast<uint8_t>(best);
      const float u = std::clamp(out[kPartClasses * plane + p], 0.0f, 1.0f),
                  v = std::clamp(out[(kPartClasses + 1) * plane + p], 0.0f, 1.0f);
      map.uv.at<cv::Vec2f>(my, mx) = best == 0 ? cv::Vec2f(0, 0) : cv::Vec2f(u, v);
    }
}
}  // namespace

int receptiveRadius(const GeneratorShape& shape) { return (shape.kernel / 2) * (2 * shape.blocks + 2); }

int64_t generatorBytesPerPixel(const GeneratorShape& shape) {
  return int64_t(sizeof(float)) * shape.channels * (4 * int64_t(shape.blocks) + 4);
}

std::vector<size_t> contextFrames(size_t t, size_t frames, int context) {
  std::vector<size_t> out;
  for (int offset : contextOffsets(context))
    out.push_back(static_cast<size_t>(std::clamp<int64_t>(int64_t(t) + offset, 0, int64_t(frames) - 1)));
  return out;
}

std::vector<UvMap> withNeighbours(UvMap centre, const std::vector<fs::path>& files, size_t t, int context) {
  std::vector<UvMap> maps;
  maps.push_back(std::move(centre));
  const std::vector<size_t> frames = contextFrames(t, files.size(), context);
  for (size_t i = 1; i < frames.size(); ++i) {  // frames[0] is t
    maps.push_back(readIuv(files[frames[i]]));
    if (maps.back().size() != maps.front().size())
      throw InputError(files[frames[i]].string(), "is not the size of its neighbour " + files[t].filename().string());
  }
  return maps;
}

UvMap generateIuv(TensorPool& pool, Generator& g, const UvMap& raw, const InferenceOptions& options,
                  const cv::Mat& mask) {
  return generateIuv(pool, g, std::vector<UvMap>{raw}, options, mask);
}

UvMap generateIuv(TensorPool& pool, Generator& g, const std::vector<UvMap>& context, const InferenceOptions& options,
                  const cv::Mat& mask) {
  if (options.every < 1) throw UsageError("inference: every must be >= 1");
  if (context.size() != size_t(2 * g.shape().context + 1))
    throw UsageError("inference: G takes " + std::to_string(2 * g.shape().context + 1) + " frames, not " +
                     std::to_string(context.size()));
  std::vector<UvMap> frames;  // G's input, as in training (the raw pixels without a map)
  for (const UvMap& m : context) {
    if (m.size() != context.front().size()) throw UsageError("inference: the frames of G's input differ in size");
    frames.push_back(options.inputMap.apply(m));
  }
  const UvMap& raw = frames.front();
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != raw.size()))
    throw UsageError("inference: the mask must be 8-bit, one channel, the IUV's size");
  const int halo = receptiveRadius(g.shape());
  UvMap map(raw.width(), raw.height());
  for (int oy = 0; oy < std::min(options.every, raw.height()); ++oy)
    for (int ox = 0; ox < std::min(options.every, raw.width()); ++ox) {
      const Grid grid{oy, ox, options.every, (raw.height() - oy + options.every - 1) / options.every,
                      (raw.width() - ox + options.every - 1) / options.every};
      // Square tiles of `side` output pixels (the whole sub-grid when it fits), each with its halo.
      const int64_t pixels = int64_t(grid.h) * grid.w;
      int side = std::max(grid.h, grid.w);
      if (pixels > options.tilePixels || (options.inputPixels > 0 && pixels > options.inputPixels)) {
        side = static_cast<int>(std::sqrt(double(options.tilePixels)));
        if (options.inputPixels > 0)
          side = std::min(side, static_cast<int>(std::sqrt(double(options.inputPixels))) - 2 * halo);
      }
      if (side < 1)
        throw UsageError("inference: a sub-grid of " + std::to_string(grid.w) + "x" + std::to_string(grid.h) +
                         " does not fit in memory, nor does a tile with G's halo of " + std::to_string(halo) +
                         " pixels; or a tile of under one pixel");
      for (int y0 = 0; y0 < grid.h; y0 += side)
        for (int x0 = 0; x0 < grid.w; x0 += side) {
          const int y1 = std::min(grid.h, y0 + side), x1 = std::min(grid.w, x0 + side);
          const int iy0 = std::max(0, y0 - halo), iy1 = std::min(grid.h, y1 + halo);
          const int ix0 = std::max(0, x0 - halo), ix1 = std::min(grid.w, x1 + halo);
          Tensor in = Tensor::fromHost(pool, inputOf(frames, grid, g.shape().partsIn, iy0, iy1, ix0, ix1));
          Tensor out(pool, {1, g.shape().outputChannels(), iy1 - iy0, ix1 - ix0});
          g.forward(in, out);
          writeOutput(out.download(), grid, iy0, iy1, ix0, ix1, y0, y1, x0, x1, mask, map);
        }
    }
  return map;
}

}  // namespace tuv
