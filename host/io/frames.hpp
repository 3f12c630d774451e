#pragma once
// Frames and masks (docs/ARCHITECTURE.md, "Data conventions" and "Command line"): a folder of images in natural order,
// a video file, or one image; masks from a mask folder, the alpha channel, or a white/black background key.
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "host/core/files.hpp"
#include "host/core/mask_params.hpp"
#include "host/core/params.hpp"

namespace tuv {

class FrameSequence {
 public:
  // A folder of .png/.jpg/.jpeg/.bmp/.tif/.tiff, a video (.mp4/.avi/.mov/.mkv/.webm), or one
  // image. Throws InputError for a missing path, an empty folder or an unreadable video.
  static FrameSequence open(const fs::path& path);

  size_t size() const { return names_.size(); }
  const std::string& name(size_t i) const { return names_[i]; }  // e.g. "frame12": outputs are named after it
  const std::vector<std::string>& names() const { return names_; }
  // The frame as stored: CV_8UC3 (BGR) or CV_8UC4 (BGRA). Throws InputError naming the file.
  cv::Mat read(size_t i) const;
  std::string source(size_t i) const;  // the file (or "video.mp4#12") a frame came from

 private:
  fs::path path_;
  std::vector<fs::path> files_;
  std::vector<std::string> names_;
  std::vector<cv::Mat> decoded_;  // a video's frames, decoded once
};

// Masks that need the whole clip, not one frame (--background estimate: host/masks/), made before
// a job's frames are read and looked up here by frame name.
class ClipMasks {
 public:
  virtual ~ClipMasks() = default;
  // CV_8UC1, 255 = the person, for frame `frameName` as read (`image`, so it is not read twice).
  virtual cv::Mat mask(const std::string& frameName, const cv::Mat& image) const = 0;
};

struct MaskOptions {
  fs::path folder;                  // masks paired by name (nonzero = foreground); wins when given
  std::string background = "auto";  // auto | alpha | white | black | estimate | none
  // A pixel within this of the key colour on every channel is background. Studio backdrops such
  // as UBC Fashion's are clean (almost all exactly 255); a wide tolerance eats soft edges.
  int keyTolerance = 8;
  // Pure black (0, 0, 0) pixels are background too: alpha-matted frames often zero the colour
  // of faint edge pixels (the official sample does), and the official code drops them.
  bool blackIsBackground = false;
  PersonMaskParams estimate;              // --background estimate
  std::shared_ptr<const ClipMasks> clip;  // the estimated masks, when the job has made them
  // The parameters users set (`--masks`, `--background`, ...; `input.*` in `tuv run`).
  void declare(ParamTable& table);
};

// Where the masks of a frame like `image` come from: "folder", "alpha", "white", "black",
// "estimate" or "none". auto: the alpha channel if it has any transparency, else a white or
// black backdrop when the image border is mostly that colour, else estimate.
std::string maskSource(const cv::Mat& image, const MaskOptions& options);
// maskSource for a whole clip: auto decided once, by the most frequent answer of a few frames
// spread over it (ties to the earliest frame's), so that every frame's mask comes the same way.
// A video that fades in from black would otherwise key its first frames on black and estimate
// the rest. Other modes are returned as they are.
std::string clipMaskSource(const FrameSequence& frames, const MaskOptions& options);
// The foreground mask (CV_8UC1, 255 = foreground) of frame `name` stored in `image`. An
// estimated mask needs options.clip (host/masks/clip_masks.hpp makes it).
cv::Mat computeMask(const cv::Mat& image, const std::string& name, const std::string& source,
                    const MaskOptions& options);
// Key-based mask with clean-up: specks removed, small holes filled.
cv::Mat keyMask(const cv::Mat& image, const cv::Scalar& key, int tolerance);

// An 8-bit BGR, BGRA or grey image as BGR (the same pixels when it is BGR already).
cv::Mat bgrOf(const cv::Mat& image8);

// 8-bit BGR/BGRA (or grey) -> CV_32FC4 in [0,1] (alpha 1 when the image has none), and back.
cv::Mat toFloat4(const cv::Mat& image8);
cv::Mat toBgr8(const cv::Mat& float4);
cv::Mat toBgra8(const cv::Mat& float4);

// For each frame, its IUV file in `iuv` (a folder, or one file for a one-frame sequence),
// paired by name: frame12 <- frame12_IUV.png | frame12_iuv.png | frame12.png | frame12.npy.
// Throws InputError naming the first frame that has none.
std::vector<fs::path> pairIuvFiles(const std::vector<std::string>& frameNames, const fs::path& iuv);
// The same for the frames `only` (a shard's): the others get an empty path and may be missing.
std::vector<fs::path> pairIuvFiles(const std::vector<std::string>& frameNames, const fs::path& iuv,
                                   const std::vector<size_t>& only);

// The IUV files of a folder (or the one file), natural order, one a frame (frameKey): its .npy
// where a PNG of the same frame is there too.
std::vector<fs::path> listIuvFiles(const fs::path& iuv);

}  // namespace tuv
