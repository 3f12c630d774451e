#include "host/viz/grid_atlas.hpp"

#include <opencv2/imgproc.hpp>

#include "host/io/frames.hpp"

namespace tuv {

cv::Mat gridAtlas(const AtlasLayout& atlas) {
  cv::Mat out(atlas.size(), CV_8UC3, cv::Scalar::all(235));
  // Lines about a pixel wide at the usual 3-5 texels per pixel, 8 cells a tile.
  const int step = std::max(4, atlas.tile / 8), width = std::max(1, atlas.tile / 40);
  for (int p = 1; p <= atlas.parts(); ++p) {
    const cv::Rect r = atlas.tileRect(p);
    cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar((p * 37) % 180, 220, 200)), bgr;
    cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
    const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
    for (int k = 0; k <= atlas.tile; k += step) {
      cv::rectangle(out, {r.x + std::min(k, r.width - width), r.y, width, r.height}, cv::Scalar(c[0], c[1], c[2]), -1);
      cv::rectangle(out, {r.x, r.y + std::min(k, r.height - width), r.width, width}, cv::Scalar(c[0], c[1], c[2]), -1);
    }
  }
  return toFloat4(out);
}

}  // namespace tuv
