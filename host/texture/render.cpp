#include "host/texture/render.hpp"

#include <algorithm>
#include <map>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"

namespace tuv {

namespace {
const std::vector<int> kHeadParts = {23, 24};  // DensePose's head, front and back
}  // namespace

std::vector<int> parsePartList(const std::string& list) {
  // DensePose numbering (docs/ARCHITECTURE.md, "Data conventions").
  static const std::map<std::string, std::vector<int>> names = {{"torso", {1, 2}},
                                                                {"right-hand", {3}},
                                                                {"left-hand", {4}},
                                                                {"hands", {3, 4}},
                                                                {"left-foot", {5}},
                                                                {"right-foot", {6}},
                                                                {"feet", {5, 6}},
                                                                {"right-upper-leg", {7, 9}},
                                                                {"left-upper-leg", {8, 10}},
                                                                {"upper-legs", {7, 8, 9, 10}},
                                                                {"right-lower-leg", {11, 13}},
                                                                {"left-lower-leg", {12, 14}},
                                                                {"lower-legs", {11, 12, 13, 14}},
                                                                {"left-upper-arm", {15, 17}},
                                                                {"right-upper-arm", {16, 18}},
                                                                {"upper-arms", {15, 16, 17, 18}},
                                                                {"left-lower-arm", {19, 21}},
                                                                {"right-lower-arm", {20, 22}},
                                                                {"lower-arms", {19, 20, 21, 22}},
                                                                {"head", kHeadParts}};
  std::vector<int> parts;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    if (auto it = names.find(item); it != names.end()) {
      parts.insert(parts.end(), it->second.begin(), it->second.end());
      continue;
    }
    size_t used = 0;
    int p = -1;
    try {
      p = std::stoi(item, &used);
    } catch (const std::exception&) {
    }
    if (used != item.size() || p < 1 || p > kMaxPart)
      throw UsageError("--keep-parts: '" + item +
                       "' is neither a part number 1..24 nor a part name (head, hands, ...)");
    parts.push_back(p);
  }
  return parts;
}

namespace {
Background backgroundFor(const RenderParams& params, const FrameInput* frame) {
  const std::string& b = params.background;
  if (b == "frames") {
    if (!frame) throw UsageError("--background frames needs --frames");
    return {&frame->image, {}};
  }
  if (b == "white") return {nullptr, cv::Scalar(1, 1, 1, 1)};
  if (b == "black") return {nullptr, cv::Scalar(0, 0, 0, 1)};
  if (b == "transparent") return {nullptr, cv::Scalar(0, 0, 0, 0)};
  throw UsageError("--background must be frames, white, black or transparent, not '" + b + "'");
}
}  // namespace

cv::Mat renderFrame(WarpKernels& warp, const UvMap& uv, const cv::Mat& texture, const RenderParams& params,
                    const FrameInput* frame) {
  const Background bg = backgroundFor(params, frame);
  if (params.keepParts.empty()) return warp.gather(uv, texture, params.atlas, params.sampling, bg);
  if (!frame) throw UsageError("--keep-parts needs --frames (the parts come from each frame's own texture)");
  // The frame's own texture (through the same UVs) replaces the kept parts' tiles wherever it
  // is filled, so those parts show the frame itself.
  const cv::Mat own = warp.splat(frame->image, uv, params.atlas, params.sampling);
  cv::Mat mixed = texture.clone();
  for (int p : params.keepParts) {
    if (p > params.atlas.parts()) continue;
    const cv::Rect r = params.atlas.tileRect(p);
    cv::Mat ownAlpha;
    cv::extractChannel(own(r), ownAlpha, 3);
    own(r).copyTo(mixed(r), ownAlpha > 0);
  }
  return warp.gather(uv, mixed, params.atlas, params.sampling, bg);
}

namespace {
bool isHead(int part) { return std::find(kHeadParts.begin(), kHeadParts.end(), part) != kHeadParts.end(); }

// 255 where the part map holds one of `parts`.
cv::Mat pixelsOfParts(const cv::Mat& partMap, const std::vector<int>& parts) {
  cv::Mat in = cv::Mat::zeros(partMap.size(), CV_8UC1);
  for (int p : parts) in |= partMap == p;
  return in;
}

// The hair around the driving head: see drivingKeptPixels. The head is the largest connected
// region of head pixels, so a stray head label elsewhere (a detector's slip) neither widens the
// reach nor grows hair of its own.
cv::Mat hairPixels(const cv::Mat& driving, const cv::Mat& dressed) {
  cv::Mat labels, stats, centroids;
  const int regions = cv::connectedComponentsWithStats(pixelsOfParts(driving, kHeadParts), labels, stats, centroids, 8);
  if (regions < 2) return cv::Mat::zeros(driving.size(), CV_8UC1);
  int largest = 1;
  for (int r = 2; r < regions; ++r)
    if (stats.at<int>(r, cv::CC_STAT_AREA) > stats.at<int>(largest, cv::CC_STAT_AREA)) largest = r;
  cv::Mat distance;  // to the nearest pixel of the head
  cv::distanceTransform(labels != largest, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  const double reach = stats.at<int>(largest, cv::CC_STAT_HEIGHT);
  return (distance <= reach) & (driving == 0) & (dressed != 0);
}
}  // namespace

cv::Mat drivingKeptPixels(const cv::Mat& driving, const cv::Mat& dressed, const std::vector<int>& keep) {
  if (driving.size() != dressed.size() || driving.type() != CV_8UC1 || dressed.type() != CV_8UC1)
    throw UsageError("drivingKeptPixels: the driving and rendered part maps must have one size, 8-bit");
  cv::Mat kept = pixelsOfParts(driving, keep);
  if (std::any_of(keep.begin(), keep.end(), isHead)) kept |= hairPixels(driving, dressed);
  return kept;
}

}  // namespace tuv
