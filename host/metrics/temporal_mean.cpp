#include "host/metrics/temporal_mean.hpp"

#include "host/core/errors.hpp"

namespace tuv {

UvMap temporalMean(const std::vector<UvMap>& window, size_t centre) {
  if (centre >= window.size()) throw Error("temporalMean: centre outside the window");
  const UvMap& t = window[centre];
  for (const UvMap& m : window)
    if (m.size() != t.size()) throw Error("temporalMean: maps of other sizes in one window");
  UvMap out = t.clone();
  for (int y = 0; y < t.height(); ++y)
    for (int x = 0; x < t.width(); ++x) {
      const uint8_t part = t.part.at<uint8_t>(y, x);
      if (part == 0) continue;
      cv::Vec2d sum(0, 0);
      int n = 0;
      for (const UvMap& m : window)
        if (m.part.at<uint8_t>(y, x) == part) sum += cv::Vec2d(m.uv.at<cv::Vec2f>(y, x)), ++n;
      out.uv.at<cv::Vec2f>(y, x) = cv::Vec2f(sum / n);  // n >= 1: frame t itself
    }
  return out;
}

}  // namespace tuv
