#pragma once
// The data model every stage shares (docs/ARCHITECTURE.md, "Data conventions"): per-pixel UV maps and texture atlas
// layouts.
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace tuv {

constexpr int kMaxPart = 24;                // DensePose parts 1..24; 0 = background / invalid
constexpr int kPartClasses = kMaxPart + 1;  // background and the 24 parts: one-hot channels, G's part logits

// Per pixel: part (0 = invalid), U and V in [0,1].
struct UvMap {
  cv::Mat part;  // CV_8UC1
  cv::Mat uv;    // CV_32FC2, (U, V); zero where part == 0

  UvMap() = default;
  UvMap(int width, int height)
      : part(height, width, CV_8UC1, cv::Scalar(0)), uv(height, width, CV_32FC2, cv::Scalar(0, 0)) {}
  // Copies share pixels (as cv::Mat does); clone() for an independent map.
  UvMap clone() const {
    UvMap m;
    m.part = part.clone();
    m.uv = uv.clone();
    return m;
  }
  int width() const { return part.cols; }
  int height() const { return part.rows; }
  cv::Size size() const { return part.size(); }
  bool empty() const { return part.empty(); }
  bool valid(int y, int x) const { return part.at<uint8_t>(y, x) != 0; }
  size_t validCount() const { return static_cast<size_t>(cv::countNonZero(part)); }
  int maxPart() const {  // the highest part index present (0: no UV)
    double m = 0;
    cv::minMaxLoc(part, nullptr, &m);
    return static_cast<int>(m);
  }
  // Drops every UV where mask == 0 (raw UVs outside the silhouette are not trusted).
  void keepInside(const cv::Mat& mask);
};

// Where each part's texels live. DensePose: 24 square tiles of N texels, 6 tile rows x 4 tile
// columns, column-major (part p -> tile row (p-1) % 6, tile column (p-1) / 6). Single chart
// (SMPL-style UV): one N x N tile, part 1. Inside a tile, texel column = U (N-1) and texel row
// = (1 - V) (N-1); sampling is clamped to the tile.
struct AtlasLayout {
  int tile = 200;
  int tileRows = 6;
  int tileCols = 4;

  static AtlasLayout densePose(int n = 200) { return {n, 6, 4}; }
  static AtlasLayout singleChart(int n) { return {n, 1, 1}; }
  int parts() const { return tileRows * tileCols; }
  int width() const { return tileCols * tile; }
  int height() const { return tileRows * tile; }
  cv::Size size() const { return {width(), height()}; }
  cv::Rect tileRect(int part) const {
    const int p = part - 1;
    return {(p / tileRows) * tile, (p % tileRows) * tile, tile, tile};
  }
  // The kernels' tile-offset table: entry p is the index (row-major, x contiguous) of the
  // top-left texel of part p's tile in the atlas; entry 0 (background) is 0 and never read.
  std::vector<int32_t> tileOffsetTable() const;
  // Where a UV points inside its tile, in texels (column U (N-1), row (1 - V)(N-1)), and back.
  cv::Point2f texelInTile(cv::Vec2f uv) const { return {uv[0] * (tile - 1), (1 - uv[1]) * (tile - 1)}; }
  cv::Vec2f uvOfTexel(cv::Point2f inTile) const { return {inTile.x / (tile - 1), 1 - inTile.y / (tile - 1)}; }
  // The same in atlas coordinates.
  cv::Point2f texelOf(int part, cv::Vec2f uv) const {
    const cv::Rect r = tileRect(part);
    return texelInTile(uv) + cv::Point2f(static_cast<float>(r.x), static_cast<float>(r.y));
  }
  // The 2 x 2 texels (tile coordinates, from x0, y0) a bilinear lookup at `inTile` reads.
  struct Footprint {
    int x0, y0;
    float ax, ay;
    float weight(int dx, int dy) const { return (dx ? ax : 1 - ax) * (dy ? ay : 1 - ay); }
  };
  Footprint footprint(cv::Point2f inTile) const {
    const int x0 = std::clamp(static_cast<int>(inTile.x), 0, tile - 2);
    const int y0 = std::clamp(static_cast<int>(inTile.y), 0, tile - 2);
    return {x0, y0, inTile.x - x0, inTile.y - y0};
  }
  // The layout an atlas image of this size has, for a tile size guess; throws on a mismatch.
  static AtlasLayout fromAtlasSize(cv::Size size, const std::string& file);
};

}  // namespace tuv
