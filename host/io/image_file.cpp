#include "host/io/image_file.hpp"

#include <cstring>

#include <opencv2/imgcodecs.hpp>

#include "host/core/errors.hpp"

namespace tuv {

cv::Mat readImage(const fs::path& path) {
  if (!fs::exists(path)) throw InputError(path.string(), "no such file");
  const std::string bytes = readFile(path);
  // A PNG ends with its IEND chunk. Checking that first catches a file cut short (an
  // interrupted copy) before libpng sees it, which would also print to stderr.
  static const unsigned char kPngMagic[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  static const unsigned char kIend[12] = {0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82};
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), kPngMagic, 8) == 0 &&
      (bytes.size() < 20 || std::memcmp(bytes.data() + bytes.size() - 12, kIend, 12) != 0))
    throw InputError(path.string(), "cannot decode image: truncated PNG (no IEND chunk at the end)");
  cv::Mat img;
  try {
    img = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data())),
                       cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
  }
  if (img.empty()) throw InputError(path.string(), "cannot decode image (truncated or not an image)");
  return img;
}

}  // namespace tuv
