#include "host/pipeline/masks_job.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"
#include "host/io/finished_outputs.hpp"
#include "host/io/iuv_io.hpp"
#include "host/masks/clip_masks.hpp"
#include "host/viz/panels.hpp"

namespace tuv {

namespace {
// The contact sheet shows every frame up to this many (evenly spread beyond), in rows of 10.
constexpr size_t kSheetFrames = 120;
constexpr int kSheetColumns = 10, kThumbnailWidth = 160;
// Masks covering more of their frame than this are reported (MasksReport::large).
constexpr double kLargeMask = 0.6;

// Frame i's panel of the contact sheet: the mask's outline over the frame, with its cover.
std::pair<cv::Mat, std::string> sheetPanel(const cv::Mat& image, const cv::Mat& mask, const std::string& name,
                                           double cover) {
  char label[96];
  std::snprintf(label, sizeof label, "%s %.0f%%", name.c_str(), 100 * cover);
  return {maskOutline(bgrOf(image), mask), label};
}
}  // namespace

MasksReport runMasks(const MasksJob& job) {
  if (job.out.empty()) throw UsageError("masks: give --out");
  const FrameSequence frames = FrameSequence::open(job.frames);
  const std::vector<size_t> selected = job.shard.select(frames.size());
  // Every frame has its IUV before anything is written.
  const std::vector<fs::path> iuvFiles = pairIuvFiles(frames.names(), job.iuv, selected);
  const MaskOptions masks = withClipMasks(job.masks, frames, job.iuv, job.quiet);
  MasksReport report;
  report.source = masks.folder.empty() ? maskSource(frames.read(0), masks) : "folder";
  makeOutputFolder(job.out);
  const FileLock writing = claimOutputFolder(job.out, job.record);
  // The sheet's frames, panelled as they go by: no frame is read twice, no mask kept.
  const std::vector<size_t> onSheet = contactFrames(selected.size(), std::min(selected.size(), kSheetFrames));
  Panels panels;
  const auto start = Clock::now();
  const bool live = ::isatty(2);
  for (size_t k = 0; k < selected.size(); ++k) {
    const size_t i = selected[k];
    const cv::Mat image = frames.read(i);
    const cv::Mat mask = computeMask(image, frames.name(i), frames.source(i), masks);
    writeImageAtomic(job.out / (frames.name(i) + ".png"), mask);
    FinishedOutputs::record(job.out, job.out / (frames.name(i) + ".png"));  // for `tuv run`'s check
    const double cover = cv::countNonZero(mask) / static_cast<double>(mask.total());
    if (std::find(onSheet.begin(), onSheet.end(), k) != onSheet.end())
      panels.push_back(sheetPanel(image, mask, frames.name(i), cover));
    report.meanCover += cover / selected.size();
    if (cover > kLargeMask) report.large.push_back(frames.name(i));
    // The estimate reads the IUV and warns of an empty one itself; other sources are told here.
    if (!masks.clip && readIuv(iuvFiles[i]).validCount() == 0) report.empty.push_back(frames.name(i));
    // A live line on a terminal; else a line each tenth of the frames.
    const size_t n = selected.size();
    if (!job.quiet && (live || (k + 1) % std::max<size_t>(1, n / 10) == 0 || k + 1 == n))
      std::fprintf(stderr, "%smasks: %zu/%zu frames, ETA %s%s", live ? "\r" : "", k + 1, n,
                   formatDuration(secondsSince(start) / (k + 1) * (n - k - 1)).c_str(), live ? "   " : "\n");
  }
  report.frames = selected.size();
  if (!job.quiet && !report.empty.empty())
    std::fprintf(stderr, "masks: warning: %zu frame(s) with an empty IUV (nobody in the picture?): %s%s\n",
                 report.empty.size(), report.empty.front().c_str(), report.empty.size() > 1 ? ", ..." : "");
  report.seconds = selected.empty() ? 0 : secondsSince(start) / selected.size();
  if (!job.quiet && live) std::fprintf(stderr, "\n");
  writeImageAtomic(job.out / "contact_sheet.png", panelGrid(panels, kSheetColumns, kThumbnailWidth));
  return report;
}

}  // namespace tuv
