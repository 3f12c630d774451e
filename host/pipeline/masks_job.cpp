#include "host/pipeline/masks_job.hpp"

#include <unistd.h>

#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"
#include "host/masks/clip_masks.hpp"
#include "host/viz/panels.hpp"

namespace tuv {

namespace {
// The contact sheet shows every frame up to this many (evenly spread beyond), in rows of 10.
constexpr size_t kSheetFrames = 120;
constexpr int kSheetColumns = 10, kThumbnailWidth = 160;
// Masks covering more of their frame than this are reported (MasksReport::large).
constexpr double kLargeMask = 0.6;

cv::Mat bgr8(const cv::Mat& image) {
  if (image.channels() == 3) return image;
  cv::Mat out;
  cv::cvtColor(image, out, cv::COLOR_BGRA2BGR);
  return out;
}

void writeSheet(const fs::path& path, const FrameSequence& frames, const std::vector<size_t>& selected,
                const std::vector<cv::Mat>& masks) {
  Panels panels;
  for (size_t k : contactFrames(selected.size(), std::min(selected.size(), kSheetFrames))) {
    const size_t i = selected[k];
    char label[96];
    std::snprintf(label, sizeof label, "%s %.0f%%", frames.name(i).c_str(),
                  100.0 * cv::countNonZero(masks[k]) / static_cast<double>(masks[k].total()));
    panels.push_back({maskOutline(bgr8(frames.read(i)), masks[k]), label});
  }
  writeImageAtomic(path, panelGrid(panels, kSheetColumns, kThumbnailWidth));
}
}  // namespace

MasksReport runMasks(const MasksJob& job) {
  if (job.out.empty()) throw UsageError("masks: give --out");
  const FrameSequence frames = FrameSequence::open(job.frames);
  const std::vector<size_t> selected = job.shard.select(frames.size());
  pairIuvFiles(frames.names(), job.iuv, selected);  // every frame has its IUV before anything is written
  const MaskOptions masks = withClipMasks(job.masks, job.frames, job.iuv, job.quiet);
  MasksReport report;
  report.source = masks.folder.empty() ? maskSource(frames.read(0), masks) : "folder";
  makeOutputFolder(job.out);
  claimOutputFolder(job.out, job.record);
  std::vector<cv::Mat> made(selected.size());
  const auto start = Clock::now();
  const bool live = ::isatty(2);
  for (size_t k = 0; k < selected.size(); ++k) {
    const size_t i = selected[k];
    made[k] = computeMask(frames.read(i), frames.name(i), frames.source(i), masks);
    writeImageAtomic(job.out / (frames.name(i) + ".png"), made[k]);
    const double cover = cv::countNonZero(made[k]) / static_cast<double>(made[k].total());
    report.meanCover += cover / selected.size();
    if (cover > kLargeMask) report.large.push_back(frames.name(i));
    // A live line on a terminal; else a line each tenth of the frames.
    const size_t n = selected.size();
    if (!job.quiet && (live || (k + 1) % std::max<size_t>(1, n / 10) == 0 || k + 1 == n))
      std::fprintf(stderr, "%smasks: %zu/%zu frames, ETA %s%s", live ? "\r" : "", k + 1, n,
                   formatDuration(secondsSince(start) / (k + 1) * (n - k - 1)).c_str(), live ? "   " : "\n");
  }
  report.frames = selected.size();
  report.seconds = selected.empty() ? 0 : secondsSince(start) / selected.size();
  if (!job.quiet && live) std::fprintf(stderr, "\n");
  writeSheet(job.out / "contact_sheet.png", frames, selected, made);
  return report;
}

}  // namespace tuv
