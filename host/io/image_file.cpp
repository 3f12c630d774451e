#include "host/io/image_file.hpp"

#include <cstring>

#include <opencv2/imgcodecs.hpp>

#include "host/core/errors.hpp"

namespace tuv {

namespace {
const unsigned char kPngMagic[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

uint32_t bigEndian32(const std::string& bytes, size_t at) {
  uint32_t v = 0;
  for (size_t i = 0; i < 4; ++i) v = v << 8 | static_cast<unsigned char>(bytes[at + i]);
  return v;
}

// OpenCV allocates the image the PNG header (IHDR) claims before it inflates a byte, up to 2^30
// pixels: a 100-byte file may cost gigabytes. Deflate expands at most 1032:1, so pixel data
// larger than 1032 times the file is a corrupt or hostile header.
void checkPngSize(const std::string& bytes, const fs::path& path) {
  if (bytes.size() < 33 || bytes.compare(12, 4, "IHDR") != 0) return;  // libpng refuses those itself
  const uint64_t width = bigEndian32(bytes, 16), height = bigEndian32(bytes, 20);
  const unsigned depth = static_cast<unsigned char>(bytes[24]), colour = static_cast<unsigned char>(bytes[25]);
  const unsigned samples = colour == 2 ? 3 : colour == 4 ? 2 : colour == 6 ? 4 : 1;  // RGB, grey+alpha, RGBA
  const uint64_t rowBytes = (width * samples * depth + 7) / 8 + 1;                   // + the filter byte
  if (static_cast<double>(height) * static_cast<double>(rowBytes) > 1032.0 * static_cast<double>(bytes.size()))
    throw InputError(path.string(), "cannot decode image: the PNG header claims " + std::to_string(width) + "x" +
                                        std::to_string(height) + " pixels, more than its " +
                                        std::to_string(bytes.size()) + " bytes can hold");
}

// OpenCV picks its decoder by the bytes, not the name, and some of its decoders abort the
// process on a bad file (GDCM asserts on a truncated DICOM: "DICM" at byte 128). Only the
// formats tuv reads (the frame extensions of isImageFile) reach it.
bool isReadableFormat(const std::string& bytes) {
  auto startsWith = [&bytes](const char* magic, size_t n) { return bytes.compare(0, n, magic, n) == 0; };
  return bytes.compare(0, 8, reinterpret_cast<const char*>(kPngMagic), 8) == 0 || startsWith("\xff\xd8\xff", 3) ||
         startsWith("BM", 2) || startsWith("II*\0", 4) || startsWith("MM\0*", 4);
}
}  // namespace

cv::Mat readImage(const fs::path& path) {
  if (!fs::exists(path)) throw InputError(path.string(), "no such file");
  const std::string bytes = readFile(path);
  // A PNG ends with its IEND chunk. Checking that first catches a file cut short (an
  // interrupted copy) before libpng sees it, which would also print to stderr.
  static const unsigned char kIend[12] = {0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82};
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), kPngMagic, 8) == 0 &&
      (bytes.size() < 20 || std::memcmp(bytes.data() + bytes.size() - 12, kIend, 12) != 0))
    throw InputError(path.string(), "cannot decode image: truncated PNG (no IEND chunk at the end)");
  checkPngSize(bytes, path);
  if (!isReadableFormat(bytes))
    throw InputError(path.string(), "cannot decode image: not a PNG, JPEG, BMP or TIFF file");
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
