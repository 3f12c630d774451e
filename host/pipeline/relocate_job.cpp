#include "host/pipeline/relocate_job.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <numeric>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"
#include "host/io/finished_outputs.hpp"
#include "host/io/frame_input.hpp"
#include "host/io/iuv_io.hpp"
#include "host/masks/clip_masks.hpp"
#include "host/pipeline/render_job.hpp"
#include "host/pipeline/texture_job.hpp"
#include "host/texture/texture.hpp"

namespace tuv {

namespace {
nlohmann::json statsJson(const RelocateStats& s) {
  return {{"texels", s.texels},
          {"flow", s.flow},
          {"matched", s.matched},
          {"into_hole", s.intoHole},
          {"unresolved", s.unresolved},
          {"seconds",
           {{"texture", s.textureSeconds},
            {"flow", s.flowSeconds},
            {"check", s.checkSeconds},
            {"match", s.matchSeconds},
            {"compose", s.composeSeconds}}}};
}

RelocateStats statsFrom(const fs::path& file) {
  try {
    const nlohmann::json j = nlohmann::json::parse(readFile(file));
    RelocateStats s;
    s.texels = j.at("texels");
    s.flow = j.at("flow");
    s.matched = j.at("matched");
    s.intoHole = j.at("into_hole");
    s.unresolved = j.at("unresolved");
    const auto& t = j.at("seconds");
    s.textureSeconds = t.at("texture");
    s.flowSeconds = t.at("flow");
    s.checkSeconds = t.at("check");
    s.matchSeconds = t.at("match");
    s.composeSeconds = t.at("compose");
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file.string(), std::string("not a relocation stats file: ") + e.what());
  }
}

// Marks the (up to four) texels a bilinear lookup of each UV reads.
void markLookups(const UvMap& uv, const AtlasLayout& atlas, cv::Mat& used) {
  for (int y = 0; y < uv.height(); ++y)
    for (int x = 0; x < uv.width(); ++x) {
      const int part = uv.part.at<uint8_t>(y, x);
      if (part == 0) continue;
      const cv::Rect tile = atlas.tileRect(part);
      const auto f = atlas.footprint(atlas.texelInTile(uv.uv.at<cv::Vec2f>(y, x)));
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx)
          if (f.weight(dx, dy) > 0) used.at<uint8_t>(tile.y + f.y0 + dy, tile.x + f.x0 + dx) = 255;
    }
}

// Per pixel, the atlas texel position (x, y) its UV points at, as a CV_32FC4 image (alpha 1).
cv::Mat pixelAtlasPositions(const UvMap& uv, const AtlasLayout& atlas) {
  cv::Mat out(uv.size(), CV_32FC4, cv::Scalar::all(0));
  for (int y = 0; y < uv.height(); ++y)
    for (int x = 0; x < uv.width(); ++x) {
      const int part = uv.part.at<uint8_t>(y, x);
      if (part == 0) continue;
      const cv::Point2f t = atlas.texelOf(part, uv.uv.at<cv::Vec2f>(y, x));
      out.at<cv::Vec4f>(y, x) = {t.x, t.y, 0, 1};
    }
  return out;
}

// T_o as it grows: the reference frame's texture, then the holes filled from other frames in
// the order they are added (nearest in time to the reference first).
struct GrowingTexture {
  cv::Mat texture, fromReference, fromOthers, used;
  GrowingTexture(const cv::Mat& reference, const AtlasLayout& atlas)
      : texture(reference.clone()),
        fromOthers(atlas.size(), CV_8UC1, cv::Scalar(0)),
        used(atlas.size(), CV_8UC1, cv::Scalar(0)) {
    cv::extractChannel(reference, fromReference, 3);
    fromReference = fromReference >= 1;
  }
  // A frame's texture through its P^f fills the texels T_o has not seen yet.
  void fill(const cv::Mat& frameTexture) {
    for (int y = 0; y < texture.rows; ++y)
      for (int x = 0; x < texture.cols; ++x) {
        cv::Vec4f& o = texture.at<cv::Vec4f>(y, x);
        const cv::Vec4f& v = frameTexture.at<cv::Vec4f>(y, x);
        if (o[3] >= 1 || v[3] < 1) continue;
        o = v;
        fromOthers.at<uint8_t>(y, x) = 255;
      }
  }
};

// The checks that need no input read.
void checkRelocateJob(const RelocateJob& job) {
  selectDevices(listDevices(), effectiveDeviceSpec(job.devices));
  if (job.tile < 2) throw UsageError("--tile must be >= 2");
  std::error_code ec;
  if (fs::exists(job.out, ec) && fs::equivalent(job.out, job.iuv, ec))
    throw UsageError("--out " + job.out.string() + " is the --iuv folder: P^f would overwrite P^o");
  if (!job.independent && job.shard.count > 1)
    throw UsageError("--shard needs --independent: progressive relocation goes through the frames in order");
}

// Frames done, and frames still to do, in the order they are processed.
struct FramesToDo {
  size_t done = 0;
  std::vector<size_t> pending;
};

// One run of the job: its inputs, T_o as it grows, and the steps in the order they run.
class RelocateRun {
 public:
  // `frames`: job.frames, opened (and its memory need checked) by the caller.
  RelocateRun(const RelocateJob& job, FrameSequence frames)
      : job_(job),
        frames_(std::move(frames)),
        ref_(findFrame(frames_, job.reference, "--reference")),
        iuvFiles_(pairIuvFiles(frames_.names(), job.iuv, neededFrames())),
        masks_(withClipMasks(job.masks, frames_, job.iuv, job.quiet)),
        atlas_(AtlasLayout::densePose(job.tile)),
        devices_(openDevices(effectiveDeviceSpec(job.devices))),
        mainWarp_(*devices_.front()),
        to_(referenceTexture(), atlas_),
        reference_(to_.texture.clone()) {}

  RelocateReport run() {
    makeOutputFolders();
    // Frames nearest in time to the reference first: the order T_o grows in.
    const std::vector<size_t> order = nearestFirst(job_.shard.select(frames_.size()));
    const FramesToDo todo = job_.independent ? skipDone(order) : resumeInOrder(order);
    RelocateReport report;
    report.frames = order.size();
    report.run = job_.independent ? relocateIndependently(todo) : relocateInOrder(todo);
    readStats(report);
    writeFramesCsv(report);
    // T_o needs every frame's P^f: with shards, the last one to finish (or a rerun) writes it.
    if (allFramesDone()) finishTexture(report);
    return report;
  }

 private:
  // This shard's frames and the reference: with --shard, the stage before may have made only those.
  std::vector<size_t> neededFrames() const {
    std::vector<size_t> needed = job_.shard.select(frames_.size());
    if (std::find(needed.begin(), needed.end(), ref_) == needed.end()) needed.push_back(ref_);
    return needed;
  }

  FrameInput load(size_t i, const fs::path& iuv) const {
    FrameInput in = loadFrameInput(frames_, i, iuv, masks_);
    checkUvRange(in.uv, iuv);
    if (in.uv.validCount() == 0 && (i == ref_ || cv::countNonZero(in.mask) > 0))
      throw InputError(iuv.string(), i == ref_ ? "no UV inside the mask of the reference frame (choose another "
                                                 "--reference)"
                                               : "no UV inside the mask");
    return in;  // empty when nobody is in the picture (an empty mask)
  }

  // T_o before any filling: the reference frame's own (densified) texture.
  cv::Mat referenceTexture() {
    const FrameInput in = load(ref_, iuvFiles_[ref_]);
    return denseTexture(mainWarp_, in.image, in.uv, atlas_);
  }

  fs::path outputOf(size_t i) const { return job_.out / (frames_.name(i) + ".npy"); }
  fs::path statsOf(size_t i) const { return job_.out / "stats" / (frames_.name(i) + ".json"); }

  void makeOutputFolders() {
    makeOutputFolder(job_.out);
    writing_ = claimOutputFolder(job_.out, job_.record);
    makeOutputFolder(job_.out / "stats");
    makeOutputFolder(job_.out / "texture");
    if (job_.png) makeOutputFolder(job_.out / "png");
  }

  std::vector<size_t> nearestFirst(std::vector<size_t> v) const {
    const size_t ref = ref_;
    std::stable_sort(v.begin(), v.end(), [ref](size_t a, size_t b) {
      return (a > ref ? a - ref : ref - a) < (b > ref ? b - ref : ref - b);
    });
    return v;
  }

  // Frame i's P^f (in `in`) joins T_o: the texels it looks up, and its colours where T_o has none.
  void grow(size_t i, const FrameInput& in) {
    if (in.uv.validCount() == 0) return;  // nobody in the picture
    markLookups(in.uv, atlas_, to_.used);
    if (job_.fillFromOthers && i != ref_) to_.fill(denseTexture(mainWarp_, in.image, in.uv, atlas_));
  }

  // Frames done by an earlier run are replayed into T_o as long as they come first in the
  // order; after the first missing one, every frame is redone (it would see another T_o).
  FramesToDo resumeInOrder(const std::vector<size_t>& order) {
    FramesToDo todo;
    const FinishedOutputs finished(job_.out);
    while (todo.done < order.size() && finished.finished(outputOf(order[todo.done]))) ++todo.done;
    for (size_t k = 0; k < todo.done; ++k) grow(order[k], load(order[k], outputOf(order[k])));
    todo.pending.assign(order.begin() + todo.done, order.end());
    return todo;
  }

  FramesToDo skipDone(const std::vector<size_t>& order) const {
    FramesToDo todo;
    const FinishedOutputs finished(job_.out);
    for (size_t i : order)
      if (!finished.finished(outputOf(i))) todo.pending.push_back(i);
    todo.done = order.size() - todo.pending.size();
    return todo;
  }

  // One frame: T_t against `against` (and through `via`), P^f written; returns P^f, and T_t in
  // `textureOut` when given.
  UvMap relocateFrame(WarpKernels& warp, size_t i, const cv::Mat& against, const FrameInput& in, const ChainLink* via,
                      cv::Mat* textureOut) const {
    if (in.uv.validCount() == 0) {  // nobody in the picture: an empty P^f, no stats
      writeIuvNpy(outputOf(i), in.uv);
      FinishedOutputs::record(job_.out, outputOf(i));
      return in.uv;
    }
    RelocateStats s;
    auto start = Clock::now();
    const cv::Mat texture = denseTexture(warp, in.image, in.uv, atlas_);
    if (textureOut) *textureOut = texture;
    const double textureSeconds = secondsSince(start);
    Correspondence c;
    if (i == ref_) {  // T_t is T_o: Q is the identity
      c = Correspondence::identity(atlas_.size(), texture);
      s.count(c);
    } else {
      c = relocate(texture, against, atlas_, job_.params, texelsPerPixel(in.uv, atlas_), &s, via);
    }
    s.textureSeconds = textureSeconds;
    start = Clock::now();
    const UvMap pf = composeUv(in.uv, c, atlas_);
    s.composeSeconds = secondsSince(start);
    std::vector<fs::path> written;
    if (job_.png) {
      written = {job_.out / "png" / (frames_.name(i) + "_IUV.png"),
                 job_.out / "png" / (frames_.name(i) + "_sources.png")};
      writeIuvPng(written[0], pf);
      writeImageAtomic(written[1], sourcesPicture(c));
    }
    written.push_back(statsOf(i));
    writeFileAtomic(statsOf(i), statsJson(s).dump(2) + "\n");
    writeIuvNpy(outputOf(i), pf);  // last: the frame's marker
    FinishedOutputs::record(job_.out, outputOf(i), written);
    return pf;
  }

  // The link to frame i's neighbour nearer the reference, which is done: its texture (kept from a
  // moment ago, or made again after a resume: the same bytes), and its Q rebuilt from its UVs (the
  // T_o position P^f gives each of its pixels, splatted through P^o) even when it was found a
  // moment ago, so that a resumed run computes the same bytes.
  ChainLink chainLink(size_t i, std::map<size_t, cv::Mat>& textures) {
    ChainLink link;
    const size_t n = i > ref_ ? i - 1 : i + 1;
    const FrameInput neighbour = load(n, iuvFiles_[n]);
    if (neighbour.uv.validCount() == 0) return link;  // nobody there: against T_o alone
    auto kept = textures.find(n);
    link.texture =
        kept != textures.end() ? kept->second : denseTexture(mainWarp_, neighbour.image, neighbour.uv, atlas_);
    if (n != ref_) textures.erase(n);  // the reference's serves both sides
    UvMap pf = readIuv(outputOf(n));
    pf.keepInside(neighbour.mask);
    link.q = denseTexture(mainWarp_, pixelAtlasPositions(pf, atlas_), neighbour.uv, atlas_);
    return link;
  }

  // One frame after the other, each against T_o grown by the frames before it (the tiles of a
  // frame run in parallel).
  RunSummary relocateInOrder(const FramesToDo& todo) {
    std::map<size_t, cv::Mat> textures{{ref_, reference_}};  // T_t of frames a later frame chains through
    auto process = [&](size_t i) {
      const FrameInput in = load(i, iuvFiles_[i]);
      const ChainLink link = job_.chain && i != ref_ ? chainLink(i, textures) : ChainLink();
      FrameInput out = in;
      out.uv = relocateFrame(mainWarp_, i, to_.texture, in, link.texture.empty() ? nullptr : &link,
                             job_.chain ? &textures[i] : nullptr);
      grow(i, out);
    };
    return runOnCpu("relocate", 1, job_.quiet, todo.pending, todo.done, cpuWorkers(process));
  }

  // Every frame against the reference frame's texture alone, in parallel on the devices.
  RunSummary relocateIndependently(const FramesToDo& todo) const {
    auto process = [&](WarpKernels& warp, size_t i) {
      relocateFrame(warp, i, reference_, load(i, iuvFiles_[i]), nullptr, nullptr);
    };
    return runOnDevices("relocate", job_.devices, job_.quiet, todo.pending, todo.done,
                        workersWith<WarpKernels>(process));
  }

  void readStats(RelocateReport& report) const {
    for (size_t i = 0; i < frames_.size(); ++i)
      if (fs::exists(statsOf(i)) && fs::exists(outputOf(i))) report.stats[frames_.name(i)] = statsFrom(statsOf(i));
  }

  void writeFramesCsv(const RelocateReport& report) const {
    std::ostringstream csv;
    csv << "frame,texels,flow,matched,into_hole,unresolved,texture_s,flow_s,check_s,match_s,compose_s\n";
    for (size_t i = 0; i < frames_.size(); ++i) {
      auto it = report.stats.find(frames_.name(i));
      if (it == report.stats.end()) continue;
      const RelocateStats& s = it->second;
      csv << frames_.name(i) << ',' << s.texels << ',' << s.flow << ',' << s.matched << ',' << s.intoHole << ','
          << s.unresolved << ',' << s.textureSeconds << ',' << s.flowSeconds << ',' << s.checkSeconds << ','
          << s.matchSeconds << ',' << s.composeSeconds << '\n';
    }
    writeFileAtomic(job_.out / "stats" / "frames.csv", csv.str());
  }

  bool allFramesDone() const {
    const FinishedOutputs finished(job_.out);  // read now: other shards may have finished frames
    for (size_t i = 0; i < frames_.size(); ++i)
      if (!finished.finished(outputOf(i))) {
        if (!job_.quiet)
          std::fprintf(stderr, "relocate: texture waits for frames from other shards (%s missing)\n",
                       frames_.name(i).c_str());
        return false;
      }
    return true;
  }

  // T_o filled from every frame (independent runs fill it only now), its holes interpolated, and
  // its coverage picture.
  void finishTexture(RelocateReport& report) {
    const auto start = Clock::now();
    if (job_.independent) {
      std::vector<size_t> all(frames_.size());
      std::iota(all.begin(), all.end(), size_t(0));
      for (size_t i : nearestFirst(all)) grow(i, load(i, outputOf(i)));
    }
    const double usedCount = std::max(1, cv::countNonZero(to_.used));
    report.coverageBefore = cv::countNonZero(to_.used & to_.fromReference) / usedCount;
    report.coverageAfter = cv::countNonZero(to_.used & (to_.fromReference | to_.fromOthers)) / usedCount;
    cv::Mat texture = to_.texture.clone();
    fillHoles(texture, atlas_);
    report.texture = job_.out / "texture" / "texture.png";
    writeTexture(report.texture, texture);
    cv::Mat coverage(atlas_.size(), CV_8UC1, cv::Scalar(0));
    coverage.setTo(128, to_.fromOthers);
    coverage.setTo(255, to_.fromReference);
    writeImageAtomic(job_.out / "texture" / "coverage.png", coverage);
    report.textureWritten = true;
    if (!job_.quiet)
      std::fprintf(stderr,
                   "relocate: texture T_o from frame %s (%.1fs): %.1f %% of the texels P^f looks up seen in it, "
                   "%.1f %% after filling from the other frames\n",
                   frames_.name(ref_).c_str(), secondsSince(start), 100 * report.coverageBefore,
                   100 * report.coverageAfter);
  }

  const RelocateJob& job_;
  const FrameSequence frames_;
  const size_t ref_;
  const std::vector<fs::path> iuvFiles_;
  const MaskOptions masks_;  // job_.masks, with the clip's estimated masks when it needs them
  const AtlasLayout atlas_;
  const std::vector<std::shared_ptr<Device>> devices_;
  WarpKernels mainWarp_;
  GrowingTexture to_;
  const cv::Mat reference_;  // T_o before any filling
  FileLock writing_;         // held while this writes into job_.out (claimOutputFolder)
};
}  // namespace

RelocateReport runRelocateJob(const RelocateJob& job) {
  validateJob(job, [](RelocateJob& j) -> int& { return j.tile; });
  checkRelocateJob(job);
  FrameSequence frames = FrameSequence::open(job.frames);
  // Measured: 170 bytes per atlas texel (T_o and the textures it grows from) and 50 per frame
  // pixel; independent frames: that for each device, else on the first.
  constexpr WorkerMemory kPerWorker{188, 64};
  requireFrameMemory("relocate", AtlasLayout::densePose(job.tile), frames.read(0).size(), kPerWorker,
                     job.independent ? frames.size() : 1, selectedDevices(job.devices));
  return RelocateRun(job, std::move(frames)).run();
}

void writeRelocateJson(const fs::path& path, const RelocateReport& report) {
  nlohmann::json frames = nlohmann::json::object();
  for (const auto& [name, s] : report.stats) frames[name] = statsJson(s);
  nlohmann::json j = summaryJson("relocate", report.frames, report.run);
  j["texture"] = report.textureWritten ? report.texture.string() : "";
  j["coverage_before"] = report.coverageBefore;
  j["coverage_after"] = report.coverageAfter;
  j["per_frame"] = frames;
  writeFileAtomic(path, j.dump(2) + "\n");
}

}  // namespace tuv
