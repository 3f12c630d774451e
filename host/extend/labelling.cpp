#include "host/extend/labelling.hpp"

#include <algorithm>

#include "host/core/uvmap.hpp"

namespace tuv {

bool partMayGrow(int part) { return part < 3 || part > 6; }  // not hands (3, 4) or feet (5, 6)
bool anyPartMayGrow(int) { return true; }

namespace {
const cv::Point kNeighbours[8] = {{-1, -1}, {0, -1}, {1, -1}, {-1, 0}, {1, 0}, {-1, 1}, {0, 1}, {1, 1}};
}  // namespace

// Grows part labels from the labelled pixels into the unlabelled ones of the mask, one front
// (one ring of 8-neighbours) at a time; each new pixel takes the most common part among its
// labelled neighbours that `allowed` accepts (ties: the lower part number), or the user's label.
// Appends the fronts, in order, to `fronts`.
void growLabels(cv::Mat& part, const cv::Mat& mask, const cv::Mat& userLabels, bool (*allowed)(int),
                std::vector<std::vector<cv::Point>>& fronts) {
  const cv::Rect frame(0, 0, part.cols, part.rows);
  auto unlabelled = [&](cv::Point p) { return mask.at<uint8_t>(p) && !part.at<uint8_t>(p); };
  std::vector<cv::Point> frontier;
  cv::Mat queued(part.size(), CV_8UC1, cv::Scalar(0));
  auto enqueueAround = [&](cv::Point p) {
    for (const cv::Point d : kNeighbours) {
      const cv::Point q = p + d;
      if (frame.contains(q) && unlabelled(q) && !queued.at<uint8_t>(q)) {
        queued.at<uint8_t>(q) = 1;
        frontier.push_back(q);
      }
    }
  };
  for (int y = 0; y < part.rows; ++y)
    for (int x = 0; x < part.cols; ++x)
      if (part.at<uint8_t>(y, x)) enqueueAround({x, y});
  while (!frontier.empty()) {
    // Row-major order: the fronts do not depend on how the frontier was found.
    std::sort(frontier.begin(), frontier.end(),
              [](cv::Point a, cv::Point b) { return a.y != b.y ? a.y < b.y : a.x < b.x; });
    std::vector<std::pair<cv::Point, int>> assigned;
    for (const cv::Point p : frontier) {
      int votes[kMaxPart + 1] = {0};
      bool anyNeighbour = false;
      for (const cv::Point d : kNeighbours) {
        const cv::Point q = p + d;
        if (!frame.contains(q)) continue;
        const int k = part.at<uint8_t>(q);
        if (!k) continue;
        anyNeighbour = true;
        if (allowed(k)) ++votes[k];
      }
      const int user = userLabels.empty() ? 0 : userLabels.at<uint8_t>(p);
      if (user > 0 && anyNeighbour) {
        assigned.emplace_back(p, user);
        continue;
      }
      const int best = static_cast<int>(std::max_element(votes + 1, votes + kMaxPart + 1) - votes);
      if (votes[best] > 0) assigned.emplace_back(p, best);
    }
    if (assigned.empty()) break;
    std::vector<cv::Point> front;
    for (const auto& [p, k] : assigned) {
      part.at<uint8_t>(p) = static_cast<uint8_t>(k);
      front.push_back(p);
    }
    fronts.push_back(front);
    for (const cv::Point p : frontier) queued.at<uint8_t>(p) = 0;
    frontier.clear();
    for (const cv::Point p : front) enqueueAround(p);
  }
}

}  // namespace tuv
