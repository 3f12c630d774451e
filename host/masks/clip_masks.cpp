#include "host/masks/clip_masks.hpp"

#include <algorithm>
#include <cstdio>
#include <deque>
#include <mutex>
#include <set>

#include <opencv2/imgproc.hpp>

#include "host/io/iuv_io.hpp"
#include "host/masks/person_mask.hpp"

namespace tuv {

namespace {
// Frames the background model learns from, spread evenly over the clip: enough for the
// background behind a moving person to show in a few of them, few enough to cost well under a
// second per megapixel.
constexpr size_t kModelFrames = 40;
// The clearance of a background sample from the support (BackgroundModelOptions), as a fraction
// of the person's height: past it, no skirt or hair reaches in most frames. Nearer, a garment
// that holds still beside the body is learnt as the scene (benchmarks/masks hard cases, mean IoU
// at 0.07 / 0.1 / 0.15: mean-dark 0.890 / 0.899 / 0.903, black-night 0.918 / 0.936 / 0.946); but
// the farther, the less the model knows near the body (the natural set's messi5 0.953 / 0.952 /
// 0.949).
constexpr double kClearance = 0.1;
// Masks kept for frames asked for again (relocation reads a frame and then its neighbour):
// the last few only, so a long clip's masks do not pile up in memory.
constexpr size_t kKeptMasks = 16;
// A mask covering more of its frame than this is probably not a person (a moving camera, a
// scene that fooled the model): say so.
constexpr double kLargeMask = 0.6;
// DensePose's spill is a thin band at its support's edge (host/masks/person_mask.cpp): a cut
// that drops more of the support than this has taken a garment of the background's colour for
// the background. The support is kept then, and the user told.
constexpr double kLostSupport = 0.1;

cv::Mat supportOf(const UvMap& iuv) { return iuv.part != 0; }

class EstimatedMasks : public ClipMasks {
 public:
  // A copy of the job's sequence: file names, or a video's decoded frames shared, not copied.
  EstimatedMasks(const FrameSequence& frames, const fs::path& iuv, const PersonMaskParams& params, bool quiet)
      : frames_(frames), iuv_(iuv), params_(params), quiet_(quiet) {}

  cv::Mat mask(const std::string& name, const cv::Mat& image) const override {
    const auto at = std::find(frames_.names().begin(), frames_.names().end(), name);
    if (at == frames_.names().end()) throw std::logic_error("estimated masks: no frame " + name);
    const size_t i = static_cast<size_t>(at - frames_.names().begin());
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& [frame, m] : kept_)
        if (frame == i) return m;
    }
    learnBackground();
    // A frame outside the model's pairing has no IUV: pairing it alone names what is missing.
    const fs::path file = !iuvFiles_[i].empty() ? iuvFiles_[i] : pairIuvFiles(frames_.names(), iuv_, {i})[i];
    const cv::Mat support = supportOf(readIuv(file));
    cv::Mat m = segmentPerson(bgrOf(image), support, model_, params_, height_);
    warnAbout(name, support, m);
    keepSupport(name, support, m);
    std::lock_guard<std::mutex> lock(mutex_);
    kept_.emplace_back(i, m);
    if (kept_.size() > kKeptMasks) kept_.pop_front();
    return m;
  }

 private:
  // Once, on first use, by whichever thread asks first.
  void learnBackground() const {
    std::call_once(learned_, [&] {
      // From the frames that have an IUV: a shard's stage before may have made only its own.
      std::set<std::string> withIuv;
      for (const fs::path& f : listIuvFiles(iuv_)) withIuv.insert(frameKey(f));
      std::vector<size_t> available;
      for (size_t i = 0; i < frames_.size(); ++i)
        if (withIuv.count(frames_.name(i)) || frames_.size() == 1) available.push_back(i);
      iuvFiles_ = pairIuvFiles(frames_.names(), iuv_, available);
      std::vector<size_t> sampled;  // evenly spread, first and last included
      const size_t m = available.size(), k = std::min(m, kModelFrames);
      for (size_t s = 0; s < k; ++s) sampled.push_back(available[k == 1 ? 0 : s * (m - 1) / (k - 1)]);
      std::vector<cv::Mat> frames, supports;
      std::vector<int> heights;
      for (size_t i : sampled) {
        frames.push_back(bgrOf(frames_.read(i)));
        supports.push_back(supportOf(readIuv(iuvFiles_[i])));
        if (const int h = supportHeight(supports.back()); h > 0) heights.push_back(h);
      }
      if (heights.empty()) return;  // nobody in any sampled frame: every support is empty too
      std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
      height_ = heights[heights.size() / 2];
      BackgroundModelOptions o;
      o.clearance = std::max(2.0, kClearance * height_);
      model_ = buildBackgroundModel(frames, supports, o);
      // A camera that moves gives no one background: a model of it would call the scene the
      // person wherever it differs. Colour and the support alone are safer then.
      if (const double agreement = model_.agreement; agreement < kStillAgreement) {
        model_ = {};
        if (!quiet_)
          std::fprintf(stderr,
                       "masks: warning: the background does not hold still (%.0f %% of it agrees with one view: a "
                       "moving camera?): masks from colour and the DensePose support alone; check them (tuv masks)\n",
                       100 * agreement);
      }
    });
  }

  void warnAbout(const std::string& name, const cv::Mat& support, const cv::Mat& mask) const {
    if (quiet_) return;
    const double cover = cv::countNonZero(mask) / static_cast<double>(mask.total());
    if (cv::countNonZero(support) == 0)
      std::fprintf(stderr, "masks: warning: frame %s has no DensePose support (nobody in the picture?): empty mask\n",
                   name.c_str());
    else if (cover > kLargeMask)
      std::fprintf(stderr, "masks: warning: the mask of frame %s covers %.0f %% of the frame: check it (tuv masks)\n",
                   name.c_str(), 100 * cover);
  }

  void keepSupport(const std::string& name, const cv::Mat& support, cv::Mat& mask) const {
    const int supportPixels = cv::countNonZero(support);
    if (supportPixels == 0) return;
    const double lost = cv::countNonZero(support & ~mask) / static_cast<double>(supportPixels);
    if (lost <= kLostSupport) return;
    mask |= support;
    if (!quiet_)
      std::fprintf(stderr,
                   "masks: warning: the estimate of frame %s dropped %.0f %% of the DensePose support (a garment of "
                   "the background's colour?): the support is kept; check it (tuv masks)\n",
                   name.c_str(), 100 * lost);
  }

  FrameSequence frames_;
  fs::path iuv_;
  mutable std::vector<fs::path> iuvFiles_;  // per frame; empty for frames without an IUV
  PersonMaskParams params_;
  bool quiet_;
  mutable std::once_flag learned_;
  mutable BackgroundModel model_;
  mutable int height_ = 0;
  mutable std::mutex mutex_;
  mutable std::deque<std::pair<size_t, cv::Mat>> kept_;  // the last masks made, oldest first
};
}  // namespace

MaskOptions withClipMasks(const MaskOptions& options, const FrameSequence& frames, const fs::path& iuv, bool quiet) {
  if (options.clip || !options.folder.empty()) return options;
  MaskOptions out = options;
  out.background = clipMaskSource(frames, options);  // auto, once for the clip
  if (out.background != "estimate") return out;
  if (!quiet)
    std::fprintf(stderr,
                 "masks: %s: no alpha channel and no backdrop: estimating the person from the frames and the raw "
                 "IUV (--background estimate; `tuv masks` shows them)\n",
                 frames.source(0).c_str());
  out.clip = std::make_shared<EstimatedMasks>(frames, iuv, options.estimate, quiet);
  return out;
}

}  // namespace tuv
