#include "host/io/video_file.hpp"

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"

namespace tuv {

VideoFile::VideoFile(fs::path path, double fps) : path_(std::move(path)), tmp_(temporaryFor(path_)), fps_(fps) {}

VideoFile::~VideoFile() {
  if (finished_) return;
  writer_.release();
  std::error_code ec;
  fs::remove(tmp_, ec);
}

void VideoFile::write(const cv::Mat& bgr8) {
  if (!writer_.isOpened()) {
    writer_.open(tmp_.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps_, bgr8.size());
    if (!writer_.isOpened()) throw InputError(path_.string(), "cannot open a video writer (mp4v)");
    size_ = bgr8.size();
  }
  // VideoWriter drops frames of another size without a word.
  if (bgr8.size() != size_)
    throw Error(path_.string() + ": a frame of " + std::to_string(bgr8.cols) + "x" + std::to_string(bgr8.rows) +
                " in a video of " + std::to_string(size_.width) + "x" + std::to_string(size_.height));
  writer_.write(bgr8);
}

void VideoFile::finish() {
  if (!writer_.isOpened()) throw Error(path_.string() + ": no frames to write");
  writer_.release();
  renameIntoPlace(tmp_, path_);
  finished_ = true;
}

}  // namespace tuv
