#include "host/pipeline/extend_stage.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>

#include "host/common/errors.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/pipeline/frame_input.hpp"
#include "host/runtime/opencl.hpp"
#include "solvers/mass_spring.hpp"

namespace tuv {

bool partMayGrow(int part) { return part < 3 || part > 6; }  // not hands (3, 4) or feet (5, 6)

namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

const cv::Point kNeighbours[8] = {{-1, -1}, {0, -1}, {1, -1}, {-1, 0}, {1, 0}, {-1, 1}, {0, 1}, {1, 1}};

// ------------------------------------------------------------------ labelling, front by front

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
    std::sort(frontier.begin(), frontier.end(), [](cv::Point a, cv::Point b) { return a.y != b.y ? a.y < b.y : a.x < b.x; });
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

bool anyPart(int) { return true; }

// ------------------------------------------------------------------ fitting

// Least-squares affine fit uv = A (x, y) + b over samples; false when they are too few or
// (nearly) collinear.
struct AffineFit {
  cv::Matx22d a;
  cv::Vec2d b;
  cv::Point origin;
  cv::Vec2d at(cv::Point p) const {
    const cv::Vec2d d(p.x - origin.x, p.y - origin.y);
    return a * d + b;
  }
};

bool fitAffine(const std::vector<cv::Point>& pts, const std::vector<cv::Vec2f>& uvs, cv::Point origin, AffineFit& fit) {
  if (pts.size() < 3) return false;
  cv::Matx33d m = cv::Matx33d::zeros();
  cv::Vec3d ru(0, 0, 0), rv(0, 0, 0);
  for (size_t i = 0; i < pts.size(); ++i) {
    const cv::Vec3d f(1, pts[i].x - origin.x, pts[i].y - origin.y);
    m += f * f.t();
    ru += f * static_cast<double>(uvs[i][0]);
    rv += f * static_cast<double>(uvs[i][1]);
  }
  // Collinear points make the normal matrix singular; relative test on its determinant.
  const double scale = m(1, 1) * m(2, 2) + 1e-12;
  if (std::abs(cv::determinant(m)) < 1e-6 * m(0, 0) * scale) return false;
  const cv::Matx33d inv = m.inv(cv::DECOMP_CHOLESKY);
  const cv::Vec3d cu = inv * ru, cv_ = inv * rv;
  fit.origin = origin;
  fit.b = cv::Vec2d(cu[0], cv_[0]);
  fit.a = cv::Matx22d(cu[1], cu[2], cv_[1], cv_[2]);
  return true;
}

// ------------------------------------------------------------------ one frame

struct PointResult {
  cv::Vec2f uv;
  int iterations = 0;
  double force = 0;
  double extrapolateSeconds = 0, solveSeconds = 0;
};

class Extender {
 public:
  Extender(UvMap& uv, const cv::Mat& raw, const ExtendParams& p) : uv_(uv), rawKnown_(raw), p_(p) {}

  // Extrapolation, then the spring solve, for new pixel q of part k. Reads only pixels that
  // already have UVs (the raw ones and earlier fronts).
  PointResult solve(cv::Point q, int k, const MassSpringSolver& solver) const {
    PointResult out;
    const auto t0 = Clock::now();
    const cv::Rect frame(0, 0, uv_.width(), uv_.height());
    std::vector<cv::Point> pts;
    std::vector<cv::Vec2f> uvs;
    AffineFit fit;
    bool fitted = false;
    for (int r = 1; r <= 6 && !fitted; ++r) {
      collect(q, k, r, 1, pts, uvs, nullptr);
      fitted = fitAffine(pts, uvs, q, fit);
    }
    cv::Vec2d start;
    if (fitted) {
      start = fit.at(q);
    } else {  // too few or collinear neighbours: their mean
      cv::Vec2d mean(0, 0);
      for (const auto& t : uvs) mean += cv::Vec2d(t[0], t[1]);
      start = uvs.empty() ? cv::Vec2d(0.5, 0.5) : mean / static_cast<double>(uvs.size());
    }
    start = cv::Vec2d(std::clamp(start[0], 0.0, 1.0), std::clamp(start[1], 0.0, 1.0));
    out.extrapolateSeconds = secondsSince(t0);

    const auto t1 = Clock::now();
    // Springs to the same-part pixels with UVs in the window: every stride-th one, and the ring
    // around the pixel. Rest lengths: image distance times the raw map's local scale.
    const int half = p_.window / 2;
    std::vector<cv::Point> springPts, rawPts;
    std::vector<cv::Vec2f> springUvs, rawUvs;
    collect(q, k, half, p_.stride, springPts, springUvs, &rawPts);
    for (size_t i = 0; i < springPts.size(); ++i)
      if (rawKnown_.at<uint8_t>(springPts[i])) rawUvs.push_back(springUvs[i]);
    const double span = p_.tile - 1;
    double scale = 0;  // texels per pixel
    AffineFit local;
    if (fitAffine(rawPts, rawUvs, q, local) || fitAffine(springPts, springUvs, q, local))
      scale = std::sqrt(std::abs(cv::determinant(local.a))) * span;
    if (!(scale > 0.05)) scale = fitted ? std::sqrt(std::abs(cv::determinant(fit.a))) * span : 1.0;
    scale = std::clamp(scale, 0.05, 50.0);
    std::vector<Spring> springs;
    springs.reserve(springPts.size());
    for (size_t i = 0; i < springPts.size(); ++i) {
      const cv::Point d = springPts[i] - q;
      springs.push_back({cv::Point2d(springUvs[i][0] * span, springUvs[i][1] * span), scale * std::hypot(d.x, d.y)});
    }
    const SpringSolution s = solver.pushThenPull(cv::Point2d(start[0] * span, start[1] * span), springs);
    // Kept inside the tile.
    out.uv = cv::Vec2f(static_cast<float>(std::clamp(s.position.x / span, 0.0, 1.0)),
                       static_cast<float>(std::clamp(s.position.y / span, 0.0, 1.0)));
    out.iterations = s.iterations;
    out.force = s.force;
    out.solveSeconds = secondsSince(t1);
    return out;
  }

  void markDone(cv::Point q) { done_.at<uint8_t>(q) = 1; }
  void initDone(const cv::Mat& done) { done_ = done.clone(); }

 private:
  // Same-part pixels with UVs within `radius` of q, on a lattice of `stride` through q, plus
  // q's 8-neighbours; `rawOnly` (if given) receives those that came with the raw map.
  void collect(cv::Point q, int k, int radius, int stride, std::vector<cv::Point>& pts, std::vector<cv::Vec2f>& uvs,
               std::vector<cv::Point>* rawOnly) const {
    pts.clear();
    uvs.clear();
    if (rawOnly) rawOnly->clear();
    const int x0 = std::max(0, q.x - radius), x1 = std::min(uv_.width() - 1, q.x + radius);
    const int y0 = std::max(0, q.y - radius), y1 = std::min(uv_.height() - 1, q.y + radius);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const bool ring = std::abs(x - q.x) <= 1 && std::abs(y - q.y) <= 1;
        if (!ring && ((x - q.x) % stride != 0 || (y - q.y) % stride != 0)) continue;
        if (!done_.at<uint8_t>(y, x) || uv_.part.at<uint8_t>(y, x) != k) continue;
        pts.emplace_back(x, y);
        uvs.push_back(uv_.uv.at<cv::Vec2f>(y, x));
        if (rawOnly && rawKnown_.at<uint8_t>(y, x)) rawOnly->emplace_back(x, y);
      }
  }

  UvMap& uv_;
  const cv::Mat& rawKnown_;  // CV_8UC1: pixels whose UV came with the raw map
  cv::Mat done_;             // CV_8UC1: pixels that have a UV (raw or an earlier front)
  const ExtendParams& p_;
};

// Which texels of each part's tile hold a pixel already, to find free room. A pixel at texel
// position x uses floor(x) (nearest lookups with the official code's truncation) and round(x)
// (rounded nearest lookups, and the heaviest bilinear weight); a point moved to free texel q is
// put at q + 1/4 (the last texel: at N - 1), where both conventions agree.
class TexelOccupancy {
 public:
  TexelOccupancy(int tile, int radius) : tile_(tile), span_(tile - 1), grids_(kMaxPart + 1) {
    for (int dy = -radius; dy <= radius; ++dy)
      for (int dx = -radius; dx <= radius; ++dx)
        if (dx || dy) offsets_.emplace_back(dx, dy);
    // Nearest first; ties in a fixed order.
    std::stable_sort(offsets_.begin(), offsets_.end(), [](cv::Point a, cv::Point b) { return a.dot(a) < b.dot(b); });
  }
  cv::Point2d position(cv::Vec2f uv) const { return {uv[0] * span_, (1 - uv[1]) * span_}; }
  int clampTexel(double t) const { return std::clamp(static_cast<int>(t), 0, tile_ - 1); }
  cv::Mat& grid(int part) {
    if (grids_[part].empty()) grids_[part] = cv::Mat(tile_, tile_, CV_8UC1, cv::Scalar(0));
    return grids_[part];
  }
  void mark(int part, cv::Vec2f uv) {
    const cv::Point2d p = position(uv);
    for (double x : {std::floor(p.x), std::floor(p.x + 0.5)})
      for (double y : {std::floor(p.y), std::floor(p.y + 0.5)}) grid(part).at<uint8_t>(clampTexel(y), clampTexel(x)) = 1;
  }
  // uv moved to the nearest free texel's centre, if it sits on a used one; false if it did not move.
  bool moveToFree(int part, cv::Vec2f& uv) {
    cv::Mat& g = grid(part);
    const cv::Point2d p = position(uv);
    bool used = false;
    for (double x : {std::floor(p.x), std::floor(p.x + 0.5)})
      for (double y : {std::floor(p.y), std::floor(p.y + 0.5)}) used = used || g.at<uint8_t>(clampTexel(y), clampTexel(x));
    if (!used) return false;
    const cv::Point t(clampTexel(p.x + 0.5), clampTexel(p.y + 0.5));
    for (const cv::Point d : offsets_) {
      const cv::Point q = t + d;
      if (q.x < 0 || q.y < 0 || q.x >= tile_ || q.y >= tile_ || g.at<uint8_t>(q)) continue;
      // q + 1/4, but the last texel is exactly N - 1 (no further room inside the tile).
      auto inside = [&](int t) { return t == tile_ - 1 ? 1.0 : (t + 0.25) / span_; };
      uv = cv::Vec2f(static_cast<float>(inside(q.x)), static_cast<float>(1 - inside(q.y)));
      return true;
    }
    return false;
  }

 private:
  int tile_;
  double span_;
  std::vector<cv::Mat> grids_;
  std::vector<cv::Point> offsets_;
};

}  // namespace

UvMap extendUv(const UvMap& raw, const cv::Mat& mask, const cv::Mat& labels, const ExtendParams& params,
               ExtendStats* statsOut) {
  ExtendStats stats;
  UvMap uv = raw.clone();
  uv.keepInside(mask);
  if (params.singleChart) uv.part.setTo(1, uv.part > 0);
  const double maskArea = cv::countNonZero(mask);
  const cv::Mat known = uv.part > 0;
  const double knownArea = cv::countNonZero(known);
  if (maskArea == 0) throw Error("the mask is empty");
  if (knownArea == 0) throw Error("no raw UV lies inside the mask (nothing to extend from)");
  stats.coverageBefore = knownArea / maskArea;

  // 2. Labelling, front by front: growing parts first, then whatever is left.
  auto t0 = Clock::now();
  std::vector<std::vector<cv::Point>> fronts;
  const cv::Mat user = params.singleChart ? cv::Mat() : labels;
  growLabels(uv.part, mask, user, params.singleChart ? anyPart : partMayGrow, fronts);
  if (!params.singleChart) growLabels(uv.part, mask, user, anyPart, fronts);
  stats.labelSeconds = secondsSince(t0);
  stats.fronts = static_cast<int>(fronts.size());

  // 3 + 4. Extrapolation and springs, front by front; a front's points in parallel.
  Extender extender(uv, known, params);
  extender.initDone(known);
  MassSpringSolver::Options solverOptions;
  solverOptions.maxIterations = params.maxIterations;
  double iterSum = 0, forceSum = 0;
  TexelOccupancy occupancy(params.tile, params.freeTexelRadius);
  if (params.freeTexelRadius > 0)
    for (int y = 0; y < uv.height(); ++y)
      for (int x = 0; x < uv.width(); ++x)
        if (known.at<uint8_t>(y, x)) occupancy.mark(uv.part.at<uint8_t>(y, x), uv.uv.at<cv::Vec2f>(y, x));
  for (const auto& front : fronts) {
    std::vector<PointResult> results(front.size());
    cv::parallel_for_(cv::Range(0, static_cast<int>(front.size())), [&](const cv::Range& range) {
      const MassSpringSolver solver(solverOptions);  // one per thread
      for (int i = range.start; i < range.end; ++i)
        results[i] = extender.solve(front[i], uv.part.at<uint8_t>(front[i]), solver);
    });
    for (size_t i = 0; i < front.size(); ++i) {
      // In row-major order, so the result does not depend on the threads.
      if (params.freeTexelRadius > 0) {
        const int part = uv.part.at<uint8_t>(front[i]);
        if (occupancy.moveToFree(part, results[i].uv)) ++stats.movedToFreeTexels;
        occupancy.mark(part, results[i].uv);
      }
      uv.uv.at<cv::Vec2f>(front[i]) = results[i].uv;
      extender.markDone(front[i]);
      iterSum += results[i].iterations;
      forceSum += results[i].force;
      stats.maxIterations = std::max(stats.maxIterations, results[i].iterations);
      stats.maxForce = std::max(stats.maxForce, results[i].force);
      stats.extrapolateSeconds += results[i].extrapolateSeconds;
      stats.solveSeconds += results[i].solveSeconds;
    }
    stats.pointsAdded += front.size();
  }
  if (stats.pointsAdded > 0) {
    stats.meanIterations = iterSum / stats.pointsAdded;
    stats.meanForce = forceSum / stats.pointsAdded;
  }
  stats.coverageAfter = cv::countNonZero((uv.part > 0) & mask) / maskArea;
  if (statsOut) *statsOut = stats;
  return uv;
}

// ------------------------------------------------------------------ the sequence job

ExtendReport runExtendJob(const ExtendJob& job) {
  const auto start = Clock::now();
  if (!job.devices.empty()) selectDevices(listDevices(), effectiveDeviceSpec(job.devices));
  const FrameSequence frames = FrameSequence::open(job.frames);
  const std::vector<fs::path> iuvFiles = pairIuvFiles(frames.names(), job.iuv);
  makeOutputFolder(job.out);
  claimOutputFolder(job.out, job.record);
  if (job.png) makeOutputFolder(job.out / "png");
  auto outputOf = [&](size_t i) { return job.out / (frames.name(i) + ".npy"); };
  const std::vector<size_t> selected = job.shard.select(frames.size());
  std::vector<size_t> pending;
  for (size_t i : selected)
    if (!fs::exists(outputOf(i)) || (job.png && !fs::exists(job.out / "png" / (frames.name(i) + "_IUV.png"))))
      pending.push_back(i);

  ExtendReport report;
  report.frames = selected.size();
  report.skipped = selected.size() - pending.size();
  std::mutex mutex;
  auto process = [&](size_t i) {
    FrameInput in = loadFrameInput(frames, i, iuvFiles[i], job.masks);  // raw UVs outside the mask dropped
    UvMap& raw = in.uv;
    if (job.params.singleChart) {
      double maxPart = 0;
      cv::minMaxLoc(raw.part, nullptr, &maxPart);
      if (maxPart > 1)
        throw InputError(iuvFiles[i].string(), "--layout single expects part 1 (or 0) everywhere, found part " +
                                                   std::to_string(static_cast<int>(maxPart)));
    }
    if (job.blackRawIsSpill) {
      std::vector<cv::Mat> ch;
      cv::split(in.image, ch);
      raw.part.setTo(0, (ch[0] + ch[1] + ch[2]) == 0);
      raw.uv.setTo(cv::Scalar(0, 0), raw.part == 0);
    }
    cv::Mat labels;
    if (!job.labels.empty()) {
      const fs::path file = job.labels / (frames.name(i) + ".png");
      labels = readImage(file);
      if (labels.channels() != 1 || labels.depth() != CV_8U || labels.size() != raw.size())
        throw InputError(file.string(), "a label map must be an 8-bit, 1-channel image of the frame's size");
      double maxLabel = 0;
      cv::minMaxLoc(labels, nullptr, &maxLabel);
      if (maxLabel > kMaxPart) throw InputError(file.string(), "label above 24");
    }
    ExtendStats stats;
    UvMap extended;
    try {
      extended = extendUv(raw, in.mask, labels, job.params, &stats);
    } catch (const InputError&) {
      throw;
    } catch (const Error& e) {
      throw InputError(iuvFiles[i].string(), e.what());  // bad input for this frame, named
    }
    writeIuvNpy(outputOf(i), extended);
    if (job.png) writeIuvPng(job.out / "png" / (frames.name(i) + "_IUV.png"), extended);
    std::lock_guard<std::mutex> lock(mutex);
    report.stats[frames.name(i)] = stats;
  };
  // Frames in parallel, one per core; a lone frame spreads its fronts over the cores instead.
  const int threads = static_cast<int>(std::min<size_t>(std::max<size_t>(pending.size(), 1),
                                                         std::max(1u, std::thread::hardware_concurrency())));
  report.processed = runOnCpu("extend", threads, job.quiet, pending, report.skipped, cpuWorkers(process)).processed;
  report.seconds = secondsSince(start);
  return report;
}

void writeExtendJson(const fs::path& path, const ExtendReport& report) {
  nlohmann::json frames = nlohmann::json::object();
  for (const auto& [name, s] : report.stats)
    frames[name] = {{"coverage_before", s.coverageBefore}, {"coverage_after", s.coverageAfter},
                    {"points_added", s.pointsAdded}, {"moved_to_free_texels", s.movedToFreeTexels}, {"fronts", s.fronts},
                    {"solver_iterations_mean", s.meanIterations}, {"solver_iterations_max", s.maxIterations},
                    {"force_mean", s.meanForce}, {"force_max", s.maxForce},
                    {"seconds_labelling", s.labelSeconds}, {"cpu_seconds_extrapolation", s.extrapolateSeconds},
                    {"cpu_seconds_solve", s.solveSeconds}};
  nlohmann::json j = {{"command", "extend"}, {"frames", report.frames}, {"processed", report.processed},
                      {"skipped", report.skipped}, {"seconds", report.seconds}, {"per_frame", frames}};
  writeFileAtomic(path, j.dump(2) + "\n");
}

}  // namespace tuv
