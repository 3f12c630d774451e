#include "host/masks/person_mask.hpp"

#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/imgproc/detail/gcgraph.hpp>

namespace tuv {

int supportHeight(const cv::Mat& support) {
  const cv::Rect box = cv::boundingRect(support);
  return box.height;
}

namespace {
// The model's evidence (in frames clear of the person, BackgroundModel::weight) from which a
// pixel's background counts as known, and below which it counts for nothing. A garment that
// holds still for a few frames beside the body agrees with itself too: below a frame and a half
// of evidence, the colour found is as likely the person's as the background's.
constexpr float kKnownWeight = 4, kDoubtfulWeight = 1.5;
// Data-term slope: the colour distance over which "background" turns into "person".
constexpr double kThresholdSoftness = 5;
// DensePose spills past the body in a thin band at its support's edge (on UBC clip 1: 90 % of
// the spilled pixels within 2 px of the edge, 95 % within 5, at a person 234 px tall). Deeper
// inside the support than this share of the person's height, a pixel is the person's whatever
// its colour: a dark dress over a dark scene must not hand strips of itself to the background.
constexpr double kSpillWidth = 0.02;
// Where more than this share of the clear background around a pixel differs from the model,
// something moves in the scene there (another person, a figure in a film): the model alone does
// not decide there. Its judgement is held within kMovingTrust and combined with the colours:
// "agrees with the background" still counts, "differs from it" no longer counts for the person
// (a scene that moves differs from any one view of it), so the colours decide there.
constexpr double kMovingShare = 0.1;
constexpr double kMovingTrust[2] = {0.1, 0.5};
// The cost of giving a pixel the label it certainly does not have.
constexpr float kCertain = 1e4f;

struct Energies {
  cv::Mat fg, bg;  // CV_32F: the cost of labelling each pixel person, background
};

// -log of a probability kept away from 0 and 1, so no single pixel decides alone.
float cost(double p) { return static_cast<float>(-std::log(std::clamp(p, 0.02, 0.98))); }

// Colour histograms of the person and of the background in one frame (16 levels a channel),
// learned where the support and the background model are sure: they judge the pixels whose
// background the model does not know (beside the body, where the person always is).
class ColourModel {
 public:
  void add(const cv::Vec3b& c, bool person) { (person ? fg_ : bg_)[bin(c)] += 1, (person ? nf_ : nb_) += 1; }
  // P(person | colour), from the two histograms with one sample's worth of smoothing.
  double person(const cv::Vec3b& c) const {
    const double f = (fg_[bin(c)] + 1) / (nf_ + kBins), b = (bg_[bin(c)] + 1) / (nb_ + kBins);
    return f / (f + b);
  }

 private:
  static constexpr int kBins = 16 * 16 * 16;
  static int bin(const cv::Vec3b& c) { return (c[0] >> 4) * 256 + (c[1] >> 4) * 16 + (c[2] >> 4); }
  std::vector<double> fg_ = std::vector<double>(kBins, 0), bg_ = std::vector<double>(kBins, 0);
  double nf_ = 0, nb_ = 0;
};

// Two independent judgements of "person" combined (their odds multiply).
double combine(double p, double q) {
  const double odds = p / std::max(1e-6, 1 - p) * q / std::max(1e-6, 1 - q);
  return odds / (1 + odds);
}

// What one frame says about each pixel before the cut (CV_32F each).
struct Evidence {
  cv::Mat outside, inside;  // distances from the support and into it
  cv::Mat prior;            // the support's: mostly the person on it, less and less away from it
  cv::Mat judged;           // the background model's P(person): far from its colour, likely
  cv::Mat confidence;       // how well the model knows the background there, 0..1
};

Evidence evidenceOf(const cv::Mat& frame, const cv::Mat& support, const BackgroundModel& model,
                    const PersonMaskParams& params, double reach) {
  Evidence ev;
  cv::distanceTransform(support == 0, ev.outside, cv::DIST_L2, 3);
  cv::distanceTransform(support != 0, ev.inside, cv::DIST_L2, 3);
  ev.prior = cv::Mat(frame.size(), CV_32F);
  ev.judged = cv::Mat(frame.size(), CV_32F, cv::Scalar(0.5));
  ev.confidence = cv::Mat(frame.size(), CV_32F, cv::Scalar(0));
  for (int y = 0; y < frame.rows; ++y)
    for (int x = 0; x < frame.cols; ++x) {
      const float out = ev.outside.at<float>(y, x);
      ev.prior.at<float>(y, x) = out == 0 ? 0.8f : static_cast<float>(0.5 * (1 - std::min(1.0, out / reach)));
      if (model.empty()) continue;
      const float w = model.weight.at<float>(y, x);
      ev.confidence.at<float>(y, x) = std::clamp((w - kDoubtfulWeight) / (kKnownWeight - kDoubtfulWeight), 0.0f, 1.0f);
      const double d = colourDistance(frame.at<cv::Vec3b>(y, x), model.colour.at<cv::Vec3f>(y, x));
      ev.judged.at<float>(y, x) = static_cast<float>(1 / (1 + std::exp(-(d - params.threshold) / kThresholdSoftness)));
    }
  return ev;
}

// The person's colours from inside the support (less what the model is sure is background),
// the background's from what the model is sure of and from beyond the reach.
ColourModel learnColours(const cv::Mat& frame, const Evidence& ev, double reach) {
  ColourModel colours;
  for (int y = 0; y < frame.rows; ++y)
    for (int x = 0; x < frame.cols; ++x) {
      const bool sureBackground = ev.confidence.at<float>(y, x) >= 1 && ev.judged.at<float>(y, x) < 0.1;
      if (ev.inside.at<float>(y, x) > 2 && !sureBackground)
        colours.add(frame.at<cv::Vec3b>(y, x), true);
      else if (sureBackground || ev.outside.at<float>(y, x) > reach)
        colours.add(frame.at<cv::Vec3b>(y, x), false);
    }
  return colours;
}

Energies dataTerm(const cv::Mat& frame, const cv::Mat& support, const BackgroundModel& model,
                  const PersonMaskParams& params, double reach, double spill, const cv::Mat& moving) {
  const Evidence ev = evidenceOf(frame, support, model, params, reach);
  const ColourModel colours = learnColours(frame, ev, reach);
  Energies e{cv::Mat(frame.size(), CV_32F), cv::Mat(frame.size(), CV_32F)};
  const bool modelled = !model.empty();
  for (int y = 0; y < frame.rows; ++y)
    for (int x = 0; x < frame.cols; ++x) {
      if (ev.inside.at<float>(y, x) > spill) {
        e.fg.at<float>(y, x) = 0;
        e.bg.at<float>(y, x) = kCertain;
        continue;
      }
      const double colour = colours.person(frame.at<cv::Vec3b>(y, x));
      const double guess = combine(ev.prior.at<float>(y, x), colour);
      const double c = ev.confidence.at<float>(y, x);
      // Where the background is known, the model decides (with the colours where the scene
      // moves); colour and support fill the gaps.
      const double byModel = ev.judged.at<float>(y, x);
      const double judged = moving.at<float>(y, x) < kMovingShare
                                ? byModel
                                : combine(std::clamp(byModel, kMovingTrust[0], kMovingTrust[1]), colour);
      double p = c * judged + (1 - c) * guess;
      if (modelled && ev.outside.at<float>(y, x) > reach) p = 0;
      e.fg.at<float>(y, x) = cost(p);
      e.bg.at<float>(y, x) = cost(1 - p);
    }
  return e;
}

// grabCut's contrast scale: 1 / (2 * mean squared colour difference of neighbours).
double contrastScale(const cv::Mat& frame) {
  double sum = 0;
  size_t n = 0;
  for (int y = 0; y < frame.rows; ++y)
    for (int x = 0; x < frame.cols; ++x) {
      const cv::Vec3d c = frame.at<cv::Vec3b>(y, x);
      if (x + 1 < frame.cols) sum += cv::norm(c - cv::Vec3d(frame.at<cv::Vec3b>(y, x + 1)), cv::NORM_L2SQR), ++n;
      if (y + 1 < frame.rows) sum += cv::norm(c - cv::Vec3d(frame.at<cv::Vec3b>(y + 1, x)), cv::NORM_L2SQR), ++n;
    }
  return sum > 0 ? n / (2 * sum) : 0;
}

cv::Mat cut(const cv::Mat& frame, const Energies& e, double smoothness) {
  const double beta = contrastScale(frame);
  const int w = frame.cols, h = frame.rows;
  cv::detail::GCGraph<float> graph(w * h, 2 * 4 * w * h);
  for (int i = 0; i < w * h; ++i) {
    graph.addVtx();
    graph.addTermWeights(i, e.bg.at<float>(i / w, i % w), e.fg.at<float>(i / w, i % w));
  }
  // 8-neighbourhood, diagonal edges weighted by 1/sqrt(2) as in grabCut.
  const int dx[] = {1, 0, 1, -1}, dy[] = {0, 1, 1, 1};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < 4; ++k) {
        const int x2 = x + dx[k], y2 = y + dy[k];
        if (x2 < 0 || x2 >= w || y2 >= h) continue;
        const cv::Vec3d diff = cv::Vec3d(frame.at<cv::Vec3b>(y, x)) - cv::Vec3d(frame.at<cv::Vec3b>(y2, x2));
        const double weight = smoothness * std::exp(-beta * diff.dot(diff)) / (k >= 2 ? std::sqrt(2.0) : 1.0);
        graph.addEdges(y * w + x, y2 * w + x2, static_cast<float>(weight), static_cast<float>(weight));
      }
  graph.maxFlow();
  cv::Mat mask(h, w, CV_8UC1);
  for (int i = 0; i < w * h; ++i) mask.at<uint8_t>(i / w, i % w) = graph.inSourceSegment(i) ? 255 : 0;
  return mask;
}

// Keeps what is connected to the support (a passer-by in the background is not the person)
// and fills the holes smaller than `maxHole` pixels.
cv::Mat cleanUp(const cv::Mat& mask, const cv::Mat& support, int maxHole) {
  cv::Mat labels;
  const int n = cv::connectedComponents(mask, labels, 8);
  std::vector<bool> keep(n, false);
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x)
      if (support.at<uint8_t>(y, x) && mask.at<uint8_t>(y, x)) keep[labels.at<int>(y, x)] = true;
  cv::Mat out = cv::Mat::zeros(mask.size(), CV_8UC1);
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x)
      if (keep[labels.at<int>(y, x)] && labels.at<int>(y, x) > 0) out.at<uint8_t>(y, x) = 255;
  cv::Mat holes, stats, centroids;
  const int m = cv::connectedComponentsWithStats(out == 0, holes, stats, centroids, 4);
  for (int l = 1; l < m; ++l)
    if (stats.at<int>(l, cv::CC_STAT_AREA) < maxHole) out.setTo(255, holes == l);
  return out;
}

// How far inside the outline the person's own colour is taken from for an edge pixel.
constexpr int kInsideRadius = 3;

// Edges are soft (a matte, motion blur, resampling): an edge pixel mixes the person's colour F
// with the background's B. Where the model knows B, the pixel belongs to the person when it is
// at least half F: alpha = (c - B).(F - B) / |F - B|^2 >= 1/2, F from the person's pixels just
// inside. The cut alone takes any mix that differs from B by the threshold, one pixel too wide.
void splitEdgePixels(const cv::Mat& frame, const BackgroundModel& model, double threshold, cv::Mat& mask) {
  cv::Mat inside;
  cv::erode(mask, inside, cv::getStructuringElement(cv::MORPH_CROSS, {3, 3}), {-1, -1}, 2);
  cv::Mat edge;
  cv::morphologyEx(mask, edge, cv::MORPH_GRADIENT, cv::getStructuringElement(cv::MORPH_CROSS, {3, 3}));
  for (int y = 0; y < frame.rows; ++y)
    for (int x = 0; x < frame.cols; ++x) {
      if (!edge.at<uint8_t>(y, x) || model.weight.at<float>(y, x) < kKnownWeight) continue;
      cv::Vec3d f(0, 0, 0);
      int n = 0;
      for (int v = std::max(0, y - kInsideRadius); v <= std::min(frame.rows - 1, y + kInsideRadius); ++v)
        for (int u = std::max(0, x - kInsideRadius); u <= std::min(frame.cols - 1, x + kInsideRadius); ++u)
          if (inside.at<uint8_t>(v, u)) f += cv::Vec3d(frame.at<cv::Vec3b>(v, u)), ++n;
      if (n == 0) continue;
      f /= n;
      const cv::Vec3d b = model.colour.at<cv::Vec3f>(y, x), c = frame.at<cv::Vec3b>(y, x);
      const cv::Vec3d fb = f - b;
      if (std::sqrt(fb.dot(fb)) < threshold) continue;  // the person looks like the background here: keep the cut
      const double alpha = (c - b).dot(fb) / fb.dot(fb);
      mask.at<uint8_t>(y, x) = alpha >= 0.5 ? 255 : 0;
    }
}

// Per pixel of `roi`, the share of the clear background (past the reach, the model sure of it)
// within two reaches that differs from the model by more than the threshold. Computed on `roi`
// grown by the window alone: the support lies inside it, so its distances and the windows' sums
// there are the whole frame's.
cv::Mat movingScene(const cv::Mat& fullFrame, const cv::Mat& fullSupport, const BackgroundModel& model,
                    const PersonMaskParams& params, double reach, const cv::Rect& roi) {
  const int half = static_cast<int>(std::ceil(2 * reach)), k = 2 * half + 1;
  const cv::Rect area =
      (roi + cv::Size(2 * half, 2 * half) - cv::Point(half, half)) & cv::Rect(0, 0, fullFrame.cols, fullFrame.rows);
  const cv::Mat frame = fullFrame(area), colour = model.colour(area), weight = model.weight(area);
  cv::Mat outside;
  cv::distanceTransform(fullSupport(area) == 0, outside, cv::DIST_L2, 3);
  cv::Mat clear(frame.size(), CV_32F, cv::Scalar(0)), differs(frame.size(), CV_32F, cv::Scalar(0));
  for (int y = 0; y < frame.rows; ++y)
    for (int x = 0; x < frame.cols; ++x) {
      if (outside.at<float>(y, x) <= reach || weight.at<float>(y, x) < kKnownWeight) continue;
      clear.at<float>(y, x) = 1;
      differs.at<float>(y, x) =
          colourDistance(frame.at<cv::Vec3b>(y, x), colour.at<cv::Vec3f>(y, x)) > params.threshold;
    }
  cv::boxFilter(clear, clear, CV_32F, {k, k}, {-1, -1}, false);
  cv::boxFilter(differs, differs, CV_32F, {k, k}, {-1, -1}, false);
  const cv::Mat share = differs / cv::max(clear, 1.0);
  return share(roi - area.tl()).clone();
}
}  // namespace

cv::Mat segmentPerson(const cv::Mat& frame, const cv::Mat& support, const BackgroundModel& model,
                      const PersonMaskParams& params, int height) {
  cv::Mat mask = cv::Mat::zeros(frame.size(), CV_8UC1);
  const int supportPixels = cv::countNonZero(support);
  if (supportPixels == 0) return mask;
  if (height <= 0) height = supportHeight(support);
  const double reach = std::max(2.0, params.reach * height);
  // Only the support's surroundings can be the person: cut there.
  const int margin = static_cast<int>(std::ceil(reach)) + 2;
  const cv::Rect roi = (cv::boundingRect(support) + cv::Size(2 * margin, 2 * margin) - cv::Point(margin, margin)) &
                       cv::Rect(0, 0, frame.cols, frame.rows);
  // A model the frame disagrees with (the scene changed, a fade from black) is no model for it.
  BackgroundModel local;
  if (!model.empty() &&
      frameAgreement(model, frame, support, reach, BackgroundModelOptions{}.tolerance) >= kStillAgreement)
    local = {model.colour(roi), model.weight(roi)};
  const cv::Mat f = frame(roi), s = support(roi);
  const double spill = std::max(1.0, kSpillWidth * height);
  const cv::Mat moving =
      local.empty() ? cv::Mat::zeros(roi.size(), CV_32F) : movingScene(frame, support, model, params, reach, roi);
  cv::Mat cutMask = cut(f, dataTerm(f, s, local, params, reach, spill, moving), params.smoothness);
  if (!local.empty()) splitEdgePixels(f, local, params.threshold, cutMask);
  cleanUp(cutMask, s, std::max(16, supportPixels / 200)).copyTo(mask(roi));
  return mask;
}

}  // namespace tuv
