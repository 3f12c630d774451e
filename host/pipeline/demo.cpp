#include "host/pipeline/demo.hpp"

#include <chrono>
#include <cmath>

#include <opencv2/imgcodecs.hpp>

#include "host/io/frames.hpp"
#include "host/io/iuv_io.hpp"
#include "host/pipeline/jobs.hpp"
#include "host/pipeline/metrics.hpp"
#include "host/warp/warp.hpp"

namespace tuv {

namespace {
// A limb: an ellipse hanging from a pivot at angle `angle` (0 = pointing down), of half
// length `a` along its axis and half width `b` across, all in units of the image size.
struct Limb {
  int part;
  cv::Point2d pivot;
  double angle, a, b;
  cv::Point2d center() const { return pivot + a * cv::Point2d(std::sin(angle), std::cos(angle)); }
  cv::Point2d end() const { return pivot + 2 * a * cv::Point2d(std::sin(angle), std::cos(angle)); }
};

void drawLimb(UvMap& uv, const Limb& limb, int size) {
  const cv::Point2d c = limb.center() * size;
  const cv::Point2d along(std::sin(limb.angle), std::cos(limb.angle)), across(along.y, -along.x);
  const double a = limb.a * size, b = limb.b * size;
  const int r = static_cast<int>(std::ceil(std::max(a, b))) + 1;
  for (int y = std::max(0, static_cast<int>(c.y) - r); y <= std::min(size - 1, static_cast<int>(c.y) + r); ++y)
    for (int x = std::max(0, static_cast<int>(c.x) - r); x <= std::min(size - 1, static_cast<int>(c.x) + r); ++x) {
      const cv::Point2d d(x + 0.5 - c.x, y + 0.5 - c.y);
      const double s = d.dot(along) / a, t = d.dot(across) / b;
      if (s * s + t * t > 1) continue;
      uv.part.at<uint8_t>(y, x) = static_cast<uint8_t>(limb.part);
      uv.uv.at<cv::Vec2f>(y, x) = cv::Vec2f(static_cast<float>(0.5 + 0.45 * t), static_cast<float>(0.5 - 0.45 * s));
    }
}
}  // namespace

cv::Mat demoTexture(const AtlasLayout& atlas) {
  cv::Mat t(atlas.size(), CV_32FC4);
  const int n = atlas.tile;
  for (int p = 1; p <= atlas.parts(); ++p) {
    const cv::Rect r = atlas.tileRect(p);
    const double hue = (p * 7 % 24) / 24.0 * 2 * M_PI;
    const cv::Vec3d base(0.5 + 0.4 * std::cos(hue), 0.5 + 0.4 * std::cos(hue + 2.1), 0.5 + 0.4 * std::cos(hue + 4.2));
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const double u = x / double(n - 1), v = y / double(n - 1);
        const bool check = ((x * 8 / n) + (y * 8 / n)) % 2 == 0;
        const double stripe = 0.5 + 0.5 * std::sin(2 * M_PI * (u + v) * 3);
        const double shade = (check ? 1.0 : 0.6) * (0.75 + 0.25 * stripe) * (0.7 + 0.3 * v);
        t.at<cv::Vec4f>(r.y + y, r.x + x) =
            cv::Vec4f(float(base[0] * shade), float(base[1] * shade), float(base[2] * shade), 1.0f);
      }
  }
  return t;
}

DemoSequence makeDemoSequence(int frames, int size, int tile) {
  DemoSequence seq;
  seq.atlas = AtlasLayout::densePose(tile);
  seq.texture = demoTexture(seq.atlas);
  for (int f = 0; f < frames; ++f) {
    const double ph = 2 * M_PI * f / std::max(frames, 1);
    const double sway = 0.05 * std::sin(ph);
    UvMap uv(size, size);
    const cv::Point2d hip(0.5 + 0.03 * std::sin(ph), 0.58), neck(0.5 + 0.03 * std::sin(ph) + 0.02 * sway, 0.28);
    // Back to front: legs, torso, arms, head. The arms swing outside the torso, so frame 0 sees
    // most of the surface the later frames show.
    const Limb upperR{7, hip + cv::Point2d(-0.05, 0), 0.35 * std::sin(ph), 0.09, 0.05};
    const Limb upperL{8, hip + cv::Point2d(0.05, 0), -0.35 * std::sin(ph), 0.09, 0.05};
    drawLimb(uv, {11, upperR.end(), upperR.angle - 0.2 * (1 + std::cos(ph)), 0.09, 0.04}, size);
    drawLimb(uv, {12, upperL.end(), upperL.angle - 0.2 * (1 - std::cos(ph)), 0.09, 0.04}, size);
    drawLimb(uv, upperR, size);
    drawLimb(uv, upperL, size);
    drawLimb(uv, {2, neck, sway, 0.16, 0.10}, size);
    const Limb armL{15, neck + cv::Point2d(0.13, 0.03), 0.25 + 0.25 * std::sin(ph), 0.07, 0.035};
    const Limb armR{16, neck + cv::Point2d(-0.13, 0.03), -0.25 - 0.25 * std::sin(ph), 0.07, 0.035};
    drawLimb(uv, armL, size);
    drawLimb(uv, armR, size);
    drawLimb(uv, {19, armL.end(), armL.angle + 0.3, 0.07, 0.035}, size);
    drawLimb(uv, {20, armR.end(), armR.angle - 0.3, 0.07, 0.035}, size);
    drawLimb(uv, {23, neck + cv::Point2d(0, -0.12), -sway, 0.07, 0.055}, size);
    seq.frames.push_back(toBgr8(gatherReference(uv, seq.texture, seq.atlas, Sampling::Bilinear,
                                                Background{nullptr, cv::Scalar(1, 1, 1, 1)})));
    seq.uv.push_back(std::move(uv));
  }
  return seq;
}

DemoResult runDemo(const fs::path& out, int frames, int size, const std::string& devices, bool quiet) {
  const auto start = std::chrono::steady_clock::now();
  const int tile = 40;  // about one texel per pixel on the limbs: the splat leaves few holes
  const DemoSequence seq = makeDemoSequence(frames, size, tile);
  const fs::path input = out / "input";
  std::error_code ec;
  fs::create_directories(input / "frames", ec);
  fs::create_directories(input / "iuv", ec);
  for (int f = 0; f < frames; ++f) {
    const std::string name = "frame" + std::to_string(f);
    writeImageAtomic(input / "frames" / (name + ".png"), seq.frames[f]);
    writeIuvNpy(input / "iuv" / (name + ".npy"), seq.uv[f]);
  }
  writeImageAtomic(input / "texture_truth.png", toBgr8(seq.texture));

  TextureJob tex;
  tex.frames = input / "frames";
  tex.iuv = input / "iuv";
  tex.out = out / "texture.png";
  tex.frame = "0";
  tex.masks.background = "white";
  tex.params.atlas = seq.atlas;
  tex.devices = devices;
  tex.quiet = quiet;
  const JobReport texReport = runTextureJob(tex);

  RenderJob render;
  render.iuv = input / "iuv";
  render.texture = out / "texture.png";
  render.out = out / "render.mp4";
  render.params.background = "white";
  render.devices = devices;
  render.quiet = quiet;
  const JobReport renderReport = renderSequence(render);

  DemoResult result;
  result.textureCoverage = texReport.coverage.empty() ? 0 : texReport.coverage.begin()->second;
  for (int f = 0; f < frames; ++f) {
    const cv::Mat rebuilt = cv::imread(renderReport.outputs[f].string());
    result.psnr.push_back(foregroundPsnr(rebuilt, seq.frames[f], seq.uv[f].part > 0));
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace tuv
