#include "host/core/uvmap.hpp"

#include "host/core/errors.hpp"

namespace tuv {

void UvMap::keepInside(const cv::Mat& mask) {
  CV_Assert(mask.size() == part.size() && mask.type() == CV_8UC1);
  part.setTo(0, mask == 0);
  uv.setTo(cv::Scalar(0, 0), part == 0);
}

std::vector<int32_t> AtlasLayout::tileOffsetTable() const {
  std::vector<int32_t> table(parts() + 1, 0);
  for (int p = 1; p <= parts(); ++p) {
    const cv::Rect r = tileRect(p);
    table[p] = r.y * width() + r.x;
  }
  return table;
}

AtlasLayout AtlasLayout::fromAtlasSize(cv::Size size, const std::string& file) {
  // 4N wide and 6N tall is the DensePose atlas; a square image is a single chart.
  if (size.width > 0 && size.width % 4 == 0 && size.height == size.width / 4 * 6) return densePose(size.width / 4);
  if (size.width > 0 && size.width == size.height) return singleChart(size.width);
  throw InputError(file, "atlas is " + std::to_string(size.width) + "x" + std::to_string(size.height) +
                             ": expected 4N x 6N (DensePose, 24 tiles) or N x N (single chart)");
}

}  // namespace tuv
