#include "host/pipeline/frame_input.hpp"

#include "host/common/errors.hpp"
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

}  // namespace tuv
