#include "host/io/frame_input.hpp"

#include "host/core/errors.hpp"
#include "host/io/iuv_io.hpp"

namespace tuv {

FrameInput loadFrameInput(const FrameSequence& frames, size_t i, const fs::path& iuvFile, const MaskOptions& masks,
                          bool dropOutsideMask) {
  FrameInput in;
  in.name = frames.name(i);
  const cv::Mat image8 = frames.read(i);
  in.uv = readIuv(iuvFile);
  if (in.uv.size() != image8.size())
    throw InputError(iuvFile.string(), "IUV is " + std::to_string(in.uv.width()) + "x" +
                                           std::to_string(in.uv.height()) + " but its frame " + frames.source(i) +
                                           " is " + std::to_string(image8.cols) + "x" + std::to_string(image8.rows));
  in.mask = computeMask(image8, in.name, frames.source(i), masks);
  if (dropOutsideMask) in.uv.keepInside(in.mask);
  in.image = toFloat4(image8);
  return in;
}

void checkUvRange(const UvMap& uv, const fs::path& file) {
  for (int y = 0; y < uv.height(); ++y)
    for (int x = 0; x < uv.width(); ++x) {
      if (!uv.valid(y, x)) continue;
      const cv::Vec2f t = uv.uv.at<cv::Vec2f>(y, x);
      if (!(t[0] >= 0 && t[0] <= 1 && t[1] >= 0 && t[1] <= 1))
        throw InputError(file.string(), "UV (" + std::to_string(t[0]) + ", " + std::to_string(t[1]) + ") at (" +
                                            std::to_string(x) + ", " + std::to_string(y) + ") is outside [0, 1]");
    }
}

}  // namespace tuv
