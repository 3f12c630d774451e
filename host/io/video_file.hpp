#pragma once
// Videos out (.mp4 / .avi, mp4v): written under a temporary name and renamed into place by
// finish(), so an interrupted run never leaves a truncated video that looks finished. The size
// is taken from the first frame.
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "host/core/files.hpp"
#include "host/core/params.hpp"

namespace tuv {

// The frame rate of the videos a command writes (`--fps`, `report.fps` in `tuv run`).
inline Param& declareFps(ParamTable& table, double& fps) {
  return table.add("fps", fps, "frame rate of the videos", {0, 1000, true});
}

class VideoFile {
 public:
  VideoFile(fs::path path, double fps);
  ~VideoFile();                     // without finish(): the temporary file is removed
  void write(const cv::Mat& bgr8);  // throws InputError naming the video when it cannot be opened
  void finish();

 private:
  fs::path path_, tmp_;
  double fps_;
  cv::VideoWriter writer_;
  cv::Size size_;
  bool finished_ = false;
};

}  // namespace tuv
