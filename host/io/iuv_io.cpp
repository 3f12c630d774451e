#include "host/io/iuv_io.hpp"

#include <cstring>
#include <regex>

#include "host/core/errors.hpp"
#include "host/io/image_file.hpp"

namespace tuv {

namespace {
void checkParts(const UvMap& uv, const fs::path& path) {
  double maxPart = 0;
  cv::Point where;
  cv::minMaxLoc(uv.part, nullptr, &maxPart, nullptr, &where);
  if (maxPart > kMaxPart)
    throw InputError(path.string(), "part index " + std::to_string(static_cast<int>(maxPart)) + " at (" +
                                        std::to_string(where.x) + ", " + std::to_string(where.y) + ") is above 24");
}
}  // namespace

bool isIuvFile(const fs::path& path) {
  const std::string e = lowerExtension(path);
  return e == ".npy" || e == ".png";
}

UvMap readIuvPng(const fs::path& path) {
  const cv::Mat img = readImage(path);
  if (img.depth() != CV_8U || img.channels() != 3)
    throw InputError(path.string(), "an IUV image must be 8-bit with 3 channels (I, U, V), this one has " +
                                        std::to_string(img.channels()) + " channel(s) of " +
                                        std::to_string(8 * img.elemSize1()) + " bits");
  UvMap uv(img.cols, img.rows);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      uv.part.at<uint8_t>(y, x) = p[0];
      if (p[0] != 0) uv.uv.at<cv::Vec2f>(y, x) = cv::Vec2f(p[1] / 255.0f, p[2] / 255.0f);
    }
  checkParts(uv, path);
  return uv;
}

void writeIuvPng(const fs::path& path, const UvMap& uv) {
  cv::Mat img(uv.size(), CV_8UC3, cv::Scalar::all(0));
  for (int y = 0; y < uv.height(); ++y)
    for (int x = 0; x < uv.width(); ++x) {
      const uint8_t part = uv.part.at<uint8_t>(y, x);
      if (part == 0) continue;
      const cv::Vec2f t = uv.uv.at<cv::Vec2f>(y, x);
      img.at<cv::Vec3b>(y, x) =
          cv::Vec3b(part, cv::saturate_cast<uint8_t>(t[0] * 255.0f), cv::saturate_cast<uint8_t>(t[1] * 255.0f));
    }
  writeImageAtomic(path, img);
}

// ------------------------------------------------------------------------------- .npy
// Format: "\x93NUMPY", major, minor, header length (2 bytes in v1, 4 in v2/3), a Python dict
// literal {'descr': '<f4', 'fortran_order': False, 'shape': (H, W, 3), }, padding, data.

namespace {
// Where a .npy file's float32 (H, W, 3) data starts, and its shape; InputError naming the file
// for anything else.
struct NpyLayout {
  size_t dataOffset = 0;
  long height = 0, width = 0;
};

NpyLayout readNpyHeader(const std::string& bytes, const std::string& file) {
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0) throw InputError(file, "not a .npy file");
  const int major = static_cast<unsigned char>(bytes[6]);
  size_t headerLen = 0, offset = 0;
  if (major == 1) {
    headerLen = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) throw InputError(file, "truncated .npy header");
    for (int i = 0; i < 4; ++i) headerLen |= static_cast<size_t>(static_cast<unsigned char>(bytes[8 + i])) << (8 * i);
    offset = 12;
  } else {
    throw InputError(file, "unsupported .npy version " + std::to_string(major));
  }
  if (offset + headerLen > bytes.size()) throw InputError(file, "truncated .npy header");
  const std::string header = bytes.substr(offset, headerLen);
  // Compiled once: building a std::regex costs more than reading a small frame.
  static const std::regex descr("'descr':\\s*'([^']*)'"), fortran("'fortran_order':\\s*True"),
      shape("'shape':\\s*\\(\\s*(\\d+)\\s*,\\s*(\\d+)\\s*,\\s*(\\d+)\\s*\\)");
  std::smatch m;
  if (!std::regex_search(header, m, descr) || m[1] != "<f4")
    throw InputError(file, "expected float32 ('<f4') data, header says " + header.substr(0, header.find('}') + 1));
  if (std::regex_search(header, m, fortran))
    throw InputError(file, "Fortran-ordered arrays are not supported (save with numpy's default C order)");
  if (!std::regex_search(header, m, shape))
    throw InputError(file, "expected shape (H, W, 3), header says " + header.substr(0, header.find('}') + 1));
  // A size of more than 9 digits is over the limit below (and beyond std::stol).
  auto size = [](const std::string& digits) { return digits.size() > 9 ? -1L : std::stol(digits); };
  const long h = size(m[1]), w = size(m[2]), c = size(m[3]);
  if (c != 3 || h <= 0 || w <= 0 || h > 65536 || w > 65536)
    throw InputError(file, "expected shape (H, W, 3) with I, U, V, got (" + m[1].str() + ", " + m[2].str() + ", " +
                               m[3].str() + ")");
  const NpyLayout layout{offset + headerLen, h, w};
  const size_t need = static_cast<size_t>(h) * w * 3 * sizeof(float);
  if (bytes.size() - layout.dataOffset != need)
    throw InputError(file, "data is " + std::to_string(bytes.size() - layout.dataOffset) + " bytes, shape needs " +
                               std::to_string(need) + " (truncated?)");
  return layout;
}
}  // namespace

UvMap readIuvNpy(const fs::path& path) {
  const std::string bytes = readFile(path);
  const std::string file = path.string();
  const NpyLayout layout = readNpyHeader(bytes, file);
  const long h = layout.height, w = layout.width;
  // Copied out pixel by pixel: the header's length need not leave the data 4-byte aligned.
  const char* data = bytes.data() + layout.dataOffset;
  UvMap uv(static_cast<int>(w), static_cast<int>(h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      float px[3];
      std::memcpy(px, data + (static_cast<size_t>(y) * w + x) * sizeof(px), sizeof(px));
      const float part = px[0];
      if (!(part >= 0 && part <= 255) || part != std::floor(part))
        throw InputError(file, "part index " + std::to_string(part) + " at (" + std::to_string(x) + ", " +
                                   std::to_string(y) + ") is not an integer in 0..24");
      if (part == 0) continue;
      if (!std::isfinite(px[1]) || !std::isfinite(px[2]))
        throw InputError(file, "non-finite UV at (" + std::to_string(x) + ", " + std::to_string(y) + ")");
      uv.part.at<uint8_t>(y, x) = static_cast<uint8_t>(part);
      uv.uv.at<cv::Vec2f>(y, x) = cv::Vec2f(px[1], px[2]);
    }
  checkParts(uv, path);
  return uv;
}

void writeFloatNpy(const fs::path& path, const cv::Mat& image) {
  CV_Assert(image.depth() == CV_32F);
  const cv::Mat data = image.isContinuous() ? image : image.clone();
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(data.rows) + ", " +
                       std::to_string(data.cols) + ", " + std::to_string(data.channels()) + "), }";
  // Pad so that the data starts on a 64-byte boundary, header ending in '\n' (format v1).
  const size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  std::string bytes = "\x93NUMPY";
  bytes.push_back(1);
  bytes.push_back(0);
  bytes.push_back(static_cast<char>(header.size() & 0xff));
  bytes.push_back(static_cast<char>(header.size() >> 8));
  bytes += header;
  bytes.append(reinterpret_cast<const char*>(data.data), data.total() * data.elemSize());
  writeFileAtomic(path, bytes);
}

void writeIuvNpy(const fs::path& path, const UvMap& uv) {
  cv::Mat iuv(uv.size(), CV_32FC3, cv::Scalar::all(0));
  for (int y = 0; y < uv.height(); ++y)
    for (int x = 0; x < uv.width(); ++x) {
      const uint8_t part = uv.part.at<uint8_t>(y, x);
      if (part == 0) continue;
      const cv::Vec2f t = uv.uv.at<cv::Vec2f>(y, x);
      iuv.at<cv::Vec3f>(y, x) = cv::Vec3f(part, t[0], t[1]);
    }
  writeFloatNpy(path, iuv);
}

UvMap readIuv(const fs::path& path) { return lowerExtension(path) == ".npy" ? readIuvNpy(path) : readIuvPng(path); }

}  // namespace tuv
