#include "host/io/frames.hpp"

#include <algorithm>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "host/core/errors.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"

namespace tuv {

namespace {
bool isImageFile(const fs::path& p) {
  static const char* exts[] = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"};
  const std::string e = lowerExtension(p);
  for (const char* x : exts)
    if (e == x) return true;
  return false;
}

bool isVideoFile(const fs::path& p) {
  static const char* exts[] = {".mp4", ".avi", ".mov", ".mkv", ".webm"};
  const std::string e = lowerExtension(p);
  for (const char* x : exts)
    if (e == x) return true;
  return false;
}

cv::Mat readImageFile(const fs::path& path) {
  cv::Mat img = readImage(path);
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 257.0);
  if (img.depth() != CV_8U) throw InputError(path.string(), "unsupported pixel depth (use 8- or 16-bit images)");
  if (img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
  return img;
}
}  // namespace

FrameSequence FrameSequence::open(const fs::path& path) {
  FrameSequence seq;
  seq.path_ = path;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    for (const auto& e : fs::directory_iterator(path, ec))
      if (e.is_regular_file() && isImageFile(e.path()) && e.path().filename().string()[0] != '.')
        seq.files_.push_back(e.path());
    if (seq.files_.empty()) throw InputError(path.string(), "folder holds no frames (.png, .jpg, .bmp, .tif)");
    naturalSort(seq.files_);
    for (const auto& f : seq.files_) seq.names_.push_back(frameKey(f));
    return seq;
  }
  if (!fs::exists(path, ec)) throw InputError(path.string(), "no such file or folder");
  if (isVideoFile(path)) {
    cv::VideoCapture cap(path.string());
    if (!cap.isOpened()) throw InputError(path.string(), "cannot open video");
    cv::Mat frame;
    while (cap.read(frame)) {
      seq.names_.push_back("frame" + std::to_string(seq.decoded_.size()));
      seq.decoded_.push_back(frame.clone());
    }
    if (seq.decoded_.empty()) throw InputError(path.string(), "video has no frames");
    return seq;
  }
  if (!isImageFile(path)) throw InputError(path.string(), "not a folder, a video or an image");
  seq.files_.push_back(path);
  seq.names_.push_back(frameKey(path));
  return seq;
}

cv::Mat FrameSequence::read(size_t i) const {
  if (!decoded_.empty()) return decoded_.at(i).clone();
  return readImageFile(files_.at(i));
}

std::string FrameSequence::source(size_t i) const {
  if (!decoded_.empty()) return path_.string() + "#" + std::to_string(i);
  return files_.at(i).string();
}

// ------------------------------------------------------------------------------- masks

cv::Mat keyMask(const cv::Mat& image, const cv::Scalar& key, int tolerance) {
  const cv::Mat bgr = bgrOf(image);
  // Background: every channel within `tolerance` of the key.
  cv::Mat diff;
  cv::absdiff(bgr, cv::Scalar(key[0], key[1], key[2]), diff);
  std::vector<cv::Mat> ch;
  cv::split(diff, ch);
  cv::Mat dist = cv::max(cv::max(ch[0], ch[1]), ch[2]);
  cv::Mat fg = dist > tolerance;
  // Clean-up: an opening removes specks of noise and compression ringing, then connected
  // components smaller than a minimum area go (foreground specks) or get filled (holes that
  // do not touch the border, e.g. a highlight on the garment that matches the key).
  cv::morphologyEx(fg, fg, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE, {3, 3}));
  const int minArea = std::max(16, static_cast<int>(image.total() / 2000));
  auto dropSmall = [&](cv::Mat& m, bool keepBorder) {
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(m, labels, stats, centroids, 8);
    for (int l = 1; l < n; ++l) {
      const int x = stats.at<int>(l, cv::CC_STAT_LEFT), y = stats.at<int>(l, cv::CC_STAT_TOP);
      const int w = stats.at<int>(l, cv::CC_STAT_WIDTH), h = stats.at<int>(l, cv::CC_STAT_HEIGHT);
      const bool touches = x == 0 || y == 0 || x + w == m.cols || y + h == m.rows;
      if (stats.at<int>(l, cv::CC_STAT_AREA) < minArea && !(keepBorder && touches)) m.setTo(0, labels == l);
    }
  };
  dropSmall(fg, false);
  cv::Mat holes = fg == 0;
  dropSmall(holes, true);  // what is left of `holes` is real background
  return holes == 0;
}

std::string maskSource(const cv::Mat& image, const MaskOptions& options) {
  if (!options.folder.empty()) return "folder";
  const std::string& mode = options.background;
  if (mode != "auto") return mode;
  const bool hasAlpha = image.channels() == 4;
  if (hasAlpha) {
    cv::Mat a;
    cv::extractChannel(image, a, 3);
    double minA = 0;
    cv::minMaxLoc(a, &minA);
    if (minA < 255) return "alpha";
  }
  // Guess a studio key from the border: most of it white (or black) means that is the backdrop.
  cv::Mat grey;
  cv::cvtColor(image, grey, hasAlpha ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  cv::Mat border = cv::Mat::zeros(grey.size(), CV_8UC1);
  cv::rectangle(border, cv::Rect(0, 0, grey.cols, grey.rows), cv::Scalar(255), 2);
  const double n = cv::countNonZero(border);
  const double white = cv::countNonZero((grey >= 255 - options.keyTolerance) & border) / n;
  const double black = cv::countNonZero((grey <= options.keyTolerance) & border) / n;
  if (white >= 0.9) return "white";
  if (black >= 0.9) return "black";
  return "estimate";
}

std::string clipMaskSource(const FrameSequence& frames, const MaskOptions& options) {
  if (!options.folder.empty()) return "folder";
  if (options.background != "auto" || frames.size() == 0) return options.background;
  // Five frames: enough to outvote a few odd ones at either end, cheap to read from a video.
  constexpr size_t kVoters = 5;
  const size_t n = frames.size(), k = std::min(n, kVoters);
  std::vector<std::pair<std::string, int>> votes;  // in the order first seen
  for (size_t s = 0; s < k; ++s) {
    const std::string how = maskSource(frames.read(k == 1 ? 0 : s * (n - 1) / (k - 1)), options);
    auto at = std::find_if(votes.begin(), votes.end(), [&](const auto& v) { return v.first == how; });
    if (at == votes.end())
      votes.emplace_back(how, 1);
    else
      ++at->second;
  }
  return std::max_element(votes.begin(), votes.end(), [](const auto& a, const auto& b) { return a.second < b.second; })
      ->first;
}

namespace {
cv::Mat maskFromFolder(const cv::Mat& image, const std::string& name, const fs::path& folder) {
  for (const char* ext : {".png", ".jpg", ".bmp", ".tif"}) {
    for (const std::string& stem : {name, name + "_mask"}) {
      const fs::path p = folder / (stem + ext);
      if (!fs::exists(p)) continue;
      cv::Mat m = readImageFile(p);
      if (m.size() != image.size())
        throw InputError(p.string(), "mask is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                                         " but its frame is " + std::to_string(image.cols) + "x" +
                                         std::to_string(image.rows));
      cv::cvtColor(m, m, m.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
      return m > 0;
    }
  }
  throw InputError(folder.string(), "no mask for frame " + name + " (expected " + name + ".png)");
}
}  // namespace

cv::Mat computeMask(const cv::Mat& image, const std::string& name, const std::string& source,
                    const MaskOptions& options) {
  const std::string how = maskSource(image, options);
  cv::Mat mask;
  if (how == "folder") {
    mask = maskFromFolder(image, name, options.folder);
  } else if (how == "alpha") {
    if (image.channels() != 4) throw InputError(source, "--background alpha, but the frame has no alpha channel");
    cv::Mat a;
    cv::extractChannel(image, a, 3);
    mask = a > 0;
  } else if (how == "white" || how == "black") {
    mask = keyMask(image, cv::Scalar::all(how == "white" ? 255 : 0), options.keyTolerance);
  } else if (how == "none") {
    mask = cv::Mat(image.size(), CV_8UC1, cv::Scalar(255));
  } else if (how == "estimate") {
    // The jobs make the clip's masks before reading frames (host/masks/clip_masks.hpp).
    if (!options.clip) throw std::logic_error("computeMask: estimated masks were not made for " + source);
    mask = options.clip->mask(name, image);
  } else {
    throw UsageError("--background must be auto, alpha, white, black, estimate or none, not '" + how + "'");
  }
  if (options.blackIsBackground) {
    std::vector<cv::Mat> ch;
    cv::split(image, ch);
    mask &= (ch[0] | ch[1] | ch[2]) != 0;
  }
  return mask;
}

// ------------------------------------------------------------------------------- conversions

cv::Mat bgrOf(const cv::Mat& image8) {
  if (image8.channels() == 3) return image8;
  cv::Mat out;
  cv::cvtColor(image8, out, image8.channels() == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
  return out;
}

cv::Mat toFloat4(const cv::Mat& image8) {
  cv::Mat bgra;
  if (image8.channels() == 4)
    bgra = image8;
  else if (image8.channels() == 3)
    cv::cvtColor(image8, bgra, cv::COLOR_BGR2BGRA);
  else
    cv::cvtColor(image8, bgra, cv::COLOR_GRAY2BGRA);
  cv::Mat f;
  bgra.convertTo(f, CV_32F, 1.0 / 255.0);
  return f;
}

cv::Mat toBgra8(const cv::Mat& float4) {
  cv::Mat out;
  float4.convertTo(out, CV_8U, 255.0);  // rounds and saturates
  return out;
}

cv::Mat toBgr8(const cv::Mat& float4) {
  cv::Mat out;
  cv::cvtColor(toBgra8(float4), out, cv::COLOR_BGRA2BGR);
  return out;
}

// ------------------------------------------------------------------------------- pairing

std::vector<fs::path> listIuvFiles(const fs::path& iuv) {
  std::error_code ec;
  std::vector<fs::path> files;
  if (fs::is_directory(iuv, ec)) {
    for (const auto& e : fs::directory_iterator(iuv, ec))
      if (e.is_regular_file() && isIuvFile(e.path()) && e.path().filename().string()[0] != '.')
        files.push_back(e.path());
    if (files.empty()) throw InputError(iuv.string(), "folder holds no IUV files (.png or .npy)");
    naturalSort(files);
    // One file a frame: a lossless .npy wins over a PNG of the same frame (as pairIuvFiles pairs
    // them), so that a folder holding both is not read twice.
    std::map<std::string, size_t> byKey;
    std::vector<fs::path> unique;
    for (const fs::path& f : files) {
      const auto [it, inserted] = byKey.emplace(frameKey(f), unique.size());
      if (inserted)
        unique.push_back(f);
      else if (lowerExtension(f) == ".npy")
        unique[it->second] = f;
    }
    return unique;
  }
  if (!fs::exists(iuv, ec)) throw InputError(iuv.string(), "no such file or folder");
  return {iuv};
}

std::vector<fs::path> pairIuvFiles(const std::vector<std::string>& frameNames, const fs::path& iuv,
                                   const std::vector<size_t>& only) {
  std::vector<std::string> names;
  for (size_t i : only) names.push_back(frameNames.at(i));
  const std::vector<fs::path> paired = pairIuvFiles(names, iuv);
  std::vector<fs::path> out(frameNames.size());
  for (size_t k = 0; k < only.size(); ++k) out[only[k]] = paired[k];
  return out;
}

std::vector<fs::path> pairIuvFiles(const std::vector<std::string>& frameNames, const fs::path& iuv) {
  const std::vector<fs::path> files = listIuvFiles(iuv);
  if (!fs::is_directory(iuv)) {
    if (frameNames.size() != 1)
      throw InputError(iuv.string(), "one IUV file for " + std::to_string(frameNames.size()) +
                                         " frames (give a folder of IUV files)");
    return files;
  }
  // By key; a lossless .npy wins over a PNG of the same frame.
  std::map<std::string, fs::path> byKey;
  for (const auto& f : files) {
    auto [it, inserted] = byKey.emplace(frameKey(f), f);
    if (!inserted && f.extension() == ".npy") it->second = f;
  }
  std::vector<fs::path> out;
  for (const auto& name : frameNames) {
    auto it = byKey.find(name);
    if (it == byKey.end())
      throw InputError(iuv.string(),
                       "no IUV for frame " + name + " (expected " + name + "_IUV.png or " + name + ".npy)");
    out.push_back(it->second);
  }
  return out;
}

}  // namespace tuv

namespace tuv {

void MaskOptions::declare(ParamTable& t) {
  t.add("masks", folder, "folder of masks paired with frames by name (nonzero = person)");
  t.add("background", background,
        "where the mask comes from without --masks: auto (alpha channel, else a white or black backdrop detected "
        "at the border, else estimate), alpha, white, black, estimate (from the frames and the raw IUV: the "
        "clip's background and the DensePose support), none (the whole frame is the person)",
        {"auto", "alpha", "white", "black", "estimate", "none"});
  t.add("black_is_background", blackIsBackground,
        "pure black (0,0,0) pixels are background too (alpha-matted frames that zero faint edges; what the "
        "official code does)");
  estimate.declare(t);
}

}  // namespace tuv
