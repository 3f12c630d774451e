#include "host/io/flow_io.hpp"

#include <opencv2/video/tracking.hpp>

#include <cstring>

#include "host/core/errors.hpp"

namespace tuv {

cv::Mat readFlow(const fs::path& path) {
  if (!fs::exists(path)) throw InputError(path.string(), "no such file");
  // Check the size first: OpenCV's reader says nothing about why it failed.
  const auto size = fs::file_size(path);
  const std::string head = readFile(path).substr(0, 12);
  if (size < 12 || head.compare(0, 4, "PIEH") != 0) throw InputError(path.string(), "not a .flo file (no PIEH tag)");
  int32_t w = 0, h = 0;
  std::memcpy(&w, head.data() + 4, 4);
  std::memcpy(&h, head.data() + 8, 4);
  if (w <= 0 || h <= 0 || w > 65536 || h > 65536) throw InputError(path.string(), "bad .flo size");
  if (size != 12 + static_cast<uint64_t>(w) * h * 8)
    throw InputError(path.string(), "truncated .flo: " + std::to_string(size) + " bytes for " + std::to_string(w) +
                                        "x" + std::to_string(h));
  cv::Mat flow = cv::readOpticalFlow(path.string());
  if (flow.empty()) throw InputError(path.string(), "cannot read .flo");
  return flow;
}

void writeFlow(const fs::path& path, const cv::Mat& flow) {
  CV_Assert(flow.type() == CV_32FC2);
  const fs::path tmp = temporaryFor(path);
  if (!cv::writeOpticalFlow(tmp.string(), flow)) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw InputError(path.string(), "cannot write .flo");
  }
  renameIntoPlace(tmp, path);
}

}  // namespace tuv
