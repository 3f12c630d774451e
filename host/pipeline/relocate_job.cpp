#include "host/pipeline/relocate_job.hpp"

#include <chrono>
#include <cstdio>
#include <numeric>
#include <sstream>

#include <nlohmann/json.hpp>

#include "host/core/errors.hpp"
#include "host/io/iuv_io.hpp"
#include "host/io/frame_input.hpp"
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

double secondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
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
cv::Mat atlasPositions(const UvMap& uv, const AtlasLayout& atlas) {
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
}  // namespace

RelocateReport runRelocateJob(const RelocateJob& job) {
  selectDevices(listDevices(), effectiveDeviceSpec(job.devices));
  if (job.tile < 2) throw UsageError("--tile must be >= 2");
  std::error_code ec;
  if (fs::exists(job.out, ec) && fs::equivalent(job.out, job.iuv, ec))
    throw UsageError("--out " + job.out.string() + " is the --iuv folder: P^f would overwrite P^o");
  if (!job.independent && job.shard.count > 1)
    throw UsageError("--shard needs --independent: progressive relocation goes through the frames in order");
  const FrameSequence frames = FrameSequence::open(job.frames);
  const size_t ref = findFrame(frames, job.reference, "--reference");
  // This shard's frames and the reference: with --shard, the stage before may have made only those.
  std::vector<size_t> needed = job.shard.select(frames.size());
  if (std::find(needed.begin(), needed.end(), ref) == needed.end()) needed.push_back(ref);
  const std::vector<fs::path> iuvFiles = pairIuvFiles(frames.names(), job.iuv, needed);
  const AtlasLayout atlas = AtlasLayout::densePose(job.tile);
  auto load = [&](size_t i, const fs::path& iuv) {
    FrameInput in = loadFrameInput(frames, i, iuv, job.masks);
    checkUvRange(in.uv, iuv);
    if (in.uv.validCount() == 0) throw InputError(iuv.string(), "no UV inside the mask");
    return in;
  };

  // T_o before any filling: the reference frame's own (densified) texture.
  const auto devices = openDevices(effectiveDeviceSpec(job.devices));
  WarpKernels mainWarp(*devices.front());
  const FrameInput referenceInput = load(ref, iuvFiles[ref]);
  GrowingTexture to(denseTexture(mainWarp, referenceInput.image, referenceInput.uv, atlas), atlas);
  const cv::Mat reference = to.texture.clone();

  makeOutputFolder(job.out);
  claimOutputFolder(job.out, job.record);
  makeOutputFolder(job.out / "stats");
  makeOutputFolder(job.out / "texture");
  if (job.png) makeOutputFolder(job.out / "png");
  auto outputOf = [&](size_t i) { return job.out / (frames.name(i) + ".npy"); };
  auto statsOf = [&](size_t i) { return job.out / "stats" / (frames.name(i) + ".json"); };
  // Frames nearest in time to the reference first: the order T_o grows in.
  auto nearestFirst = [ref](std::vector<size_t> v) {
    std::stable_sort(v.begin(), v.end(), [ref](size_t a, size_t b) {
      return (a > ref ? a - ref : ref - a) < (b > ref ? b - ref : ref - b);
    });
    return v;
  };
  const std::vector<size_t> order = nearestFirst(job.shard.select(frames.size()));
  std::vector<size_t> pending;
  size_t done = 0;
  if (!job.independent) {
    // Frames done by an earlier run are replayed into T_o as long as they come first in the
    // order; after the first missing one, every frame is redone (it would see another T_o).
    while (done < order.size() && fs::exists(outputOf(order[done]))) ++done;
    for (size_t k = 0; k < done; ++k) {
      const FrameInput in = load(order[k], outputOf(order[k]));
      markLookups(in.uv, atlas, to.used);
      if (job.fillFromOthers && order[k] != ref) to.fill(denseTexture(mainWarp, in.image, in.uv, atlas));
    }
    pending.assign(order.begin() + done, order.end());
  } else {
    for (size_t i : order)
      if (!fs::exists(outputOf(i))) pending.push_back(i);
    done = order.size() - pending.size();
  }

  RelocateReport report;
  report.frames = order.size();
  // One frame: T_t against `against` (and through `via`), P^f written; returns P^f, and T_t in
  // `textureOut` when given.
  auto relocateFrame = [&](WarpKernels& warp, size_t i, const cv::Mat& against, const FrameInput& in,
                           const ChainLink* via, cv::Mat* textureOut) {
    RelocateStats s;
    auto start = std::chrono::steady_clock::now();
    const cv::Mat texture = denseTexture(warp, in.image, in.uv, atlas);
    if (textureOut) *textureOut = texture;
    const double textureSeconds = secondsSince(start);
    Correspondence c;
    if (i == ref) {  // T_t is T_o: Q is the identity
      c = Correspondence::identity(atlas.size(), texture);
      s.count(c);
    } else {
      c = relocate(texture, against, atlas, job.params, texelsPerPixel(in.uv, atlas), &s, via);
    }
    s.textureSeconds = textureSeconds;
    start = std::chrono::steady_clock::now();
    const UvMap pf = composeUv(in.uv, c, atlas);
    s.composeSeconds = secondsSince(start);
    if (job.png) {
      writeIuvPng(job.out / "png" / (frames.name(i) + "_IUV.png"), pf);
      writeImageAtomic(job.out / "png" / (frames.name(i) + "_sources.png"), sourcesPicture(c));
    }
    writeFileAtomic(statsOf(i), statsJson(s).dump(2) + "\n");
    writeIuvNpy(outputOf(i), pf);  // last: its presence marks the frame done
    return pf;
  };
  if (!job.independent) {
    // One frame after the other, each against T_o grown by the frames before it (the tiles of
    // a frame run in parallel).
    std::map<size_t, cv::Mat> textures{{ref, reference}};  // T_t of frames a later frame chains through
    auto process = [&](size_t i) {
      const FrameInput in = load(i, iuvFiles[i]);
      ChainLink link;
      if (job.chain && i != ref) {
        // The neighbour nearer the reference is done: its texture (kept from a moment ago, or
        // made again after a resume: the same bytes), and its Q rebuilt from its UVs (the T_o
        // position P^f gives each of its pixels, splatted through P^o) even when it was found a
        // moment ago, so that a resumed run computes the same bytes.
        const size_t n = i > ref ? i - 1 : i + 1;
        const FrameInput neighbour = load(n, iuvFiles[n]);
        auto kept = textures.find(n);
        link.texture = kept != textures.end() ? kept->second : denseTexture(mainWarp, neighbour.image, neighbour.uv, atlas);
        if (n != ref) textures.erase(n);  // the reference's serves both sides
        UvMap pf = readIuv(outputOf(n));
        pf.keepInside(neighbour.mask);
        link.q = denseTexture(mainWarp, atlasPositions(pf, atlas), neighbour.uv, atlas);
      }
      FrameInput out = in;
      out.uv = relocateFrame(mainWarp, i, to.texture, in, link.texture.empty() ? nullptr : &link,
                             job.chain ? &textures[i] : nullptr);
      markLookups(out.uv, atlas, to.used);
      if (job.fillFromOthers && i != ref) to.fill(denseTexture(mainWarp, out.image, out.uv, atlas));
    };
    report.run = runOnCpu("relocate", 1, job.quiet, pending, done, cpuWorkers(process));
  } else {
    auto process = [&](WarpKernels& warp, size_t i) {
      relocateFrame(warp, i, reference, load(i, iuvFiles[i]), nullptr, nullptr);
    };
    report.run = runOnDevices("relocate", job.devices, job.quiet, pending, done, workersWith<WarpKernels>(process));
  }

  for (size_t i = 0; i < frames.size(); ++i)
    if (fs::exists(statsOf(i)) && fs::exists(outputOf(i))) report.stats[frames.name(i)] = statsFrom(statsOf(i));
  {
    std::ostringstream csv;
    csv << "frame,texels,flow,matched,into_hole,unresolved,texture_s,flow_s,check_s,match_s,compose_s\n";
    for (size_t i = 0; i < frames.size(); ++i) {
      auto it = report.stats.find(frames.name(i));
      if (it == report.stats.end()) continue;
      const RelocateStats& s = it->second;
      csv << frames.name(i) << ',' << s.texels << ',' << s.flow << ',' << s.matched << ',' << s.intoHole << ','
          << s.unresolved << ',' << s.textureSeconds << ',' << s.flowSeconds << ',' << s.checkSeconds << ','
          << s.matchSeconds << ',' << s.composeSeconds << '\n';
    }
    writeFileAtomic(job.out / "stats" / "frames.csv", csv.str());
  }

  // T_o needs every frame's P^f: with shards, the last one to finish (or a rerun) writes it.
  for (size_t i = 0; i < frames.size(); ++i)
    if (!fs::exists(outputOf(i))) {
      if (!job.quiet)
        std::fprintf(stderr, "relocate: texture waits for frames from other shards (%s missing)\n",
                     frames.name(i).c_str());
      return report;
    }
  const auto start = std::chrono::steady_clock::now();
  if (job.independent) {
    std::vector<size_t> all(frames.size());
    std::iota(all.begin(), all.end(), size_t(0));
    for (size_t i : nearestFirst(all)) {
      const FrameInput in = load(i, outputOf(i));
      markLookups(in.uv, atlas, to.used);
      if (job.fillFromOthers && i != ref) to.fill(denseTexture(mainWarp, in.image, in.uv, atlas));
    }
  }
  const double usedCount = std::max(1, cv::countNonZero(to.used));
  report.coverageBefore = cv::countNonZero(to.used & to.fromReference) / usedCount;
  report.coverageAfter = cv::countNonZero(to.used & (to.fromReference | to.fromOthers)) / usedCount;
  cv::Mat texture = to.texture.clone();
  fillHoles(texture, atlas);
  report.texture = job.out / "texture" / "texture.png";
  writeTexture(report.texture, texture);
  cv::Mat coverage(atlas.size(), CV_8UC1, cv::Scalar(0));
  coverage.setTo(128, to.fromOthers);
  coverage.setTo(255, to.fromReference);
  writeImageAtomic(job.out / "texture" / "coverage.png", coverage);
  report.textureWritten = true;
  if (!job.quiet)
    std::fprintf(stderr,
                 "relocate: texture T_o from frame %s (%.1fs): %.1f %% of the texels P^f looks up seen in it, "
                 "%.1f %% after filling from the other frames\n",
                 frames.name(ref).c_str(), secondsSince(start), 100 * report.coverageBefore,
                 100 * report.coverageAfter);
  return report;
}

void writeRelocateJson(const fs::path& path, const RelocateReport& report) {
  nlohmann::json frames = nlohmann::json::object();
  for (const auto& [name, s] : report.stats) frames[name] = statsJson(s);
  nlohmann::json j = {{"command", "relocate"},
                      {"frames", report.frames},
                      {"processed", report.run.processed},
                      {"skipped", report.run.skipped},
                      {"seconds", report.run.seconds},
                      {"frames_per_device", report.run.framesPerDevice},
                      {"texture", report.textureWritten ? report.texture.string() : ""},
                      {"coverage_before", report.coverageBefore},
                      {"coverage_after", report.coverageAfter},
                      {"per_frame", frames}};
  writeFileAtomic(path, j.dump(2) + "\n");
}

}  // namespace tuv
