// One UV-optimization step (gradient through both paths + smoothness + Adam update) at
// 256x256, 720x940 and 1024x1024 (atlas N = 200, every pixel foreground), beside the same
// objective and step in PyTorch on the CPU (benchmarks/reference/uvopt_torch.py, Debian's
// python3-torch), measured in the same run on the same cores.
//
//   build/tuv_bench_uvopt [steps]        (TUV_DEVICES picks the device; default 20 steps)
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "benchmarks/bench_inputs.hpp"
#include "host/io/frames.hpp"
#include "host/io/iuv_io.hpp"
#include "host/optimize/optimizer.hpp"
#include <opencv2/imgproc.hpp>
#include <unistd.h>

using namespace tuv;
namespace fs = std::filesystem;

namespace {
double secondsFor(UvOptimizer& opt, const cv::Mat& image, const UvMap& uv, const AtlasLayout& atlas, int steps) {
  OptimizeParams p;
  p.steps = steps;
  p.lossEvery = 0;
  const auto t0 = std::chrono::steady_clock::now();
  opt.optimize(image, uv, atlas, p);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// ms per step of the PyTorch reference, or a negative number when it cannot run.
double torchMsPerStep(const fs::path& dir, int steps) {
  const std::string script = std::string(TUV_SOURCE_DIR) + "/benchmarks/reference/uvopt_torch.py";
  const std::string cmd = "/usr/bin/python3 " + script + " --image " + (dir / "image.npy").string() + " --iuv " +
                          (dir / "iuv.npy").string() + " --steps " + std::to_string(steps) + " 2>&1";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  if (!pipe) return -1;
  char line[512];
  double ms = -1;
  while (fgets(line, sizeof line, pipe.get()))
    if (std::sscanf(line, "ms_per_step %lf", &ms) != 1 && std::string(line).find("Error") != std::string::npos)
      std::fprintf(stderr, "torch: %s", line);
  return ms;
}
}  // namespace

int main(int argc, char** argv) {
  const int steps = argc > 1 ? std::atoi(argv[1]) : 20;
  auto devices = openDevices(effectiveDeviceSpec(""));
  UvOptimizer opt(*devices[0]);
  const AtlasLayout atlas = AtlasLayout::densePose(200);
  const cv::Mat texture = bench::patternedAtlas(200);
  const fs::path dir = fs::temp_directory_path() / ("tuv-bench-uvopt-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::printf("one optimization step (image + smoothness terms, Adam), every pixel foreground, atlas N = 200\n");
  std::printf("device: %s; PyTorch %s threads\n", devices[0]->info().name.c_str(), "all CPU");
  std::printf("%-11s %12s %12s %8s %18s\n", "size", "tuv ms/step", "torch ms/step", "ratio", "fg Mpx*steps/s (tuv)");
  for (const auto& [w, h] : {std::pair{256, 256}, std::pair{720, 940}, std::pair{1024, 1024}}) {
    const UvMap uv = bench::blockUvMap(w, h);
    const cv::Mat image = gatherReference(uv, texture, atlas, Sampling::Bilinear);
    secondsFor(opt, image, uv, atlas, 2);  // warm-up: kernel builds
    // The setup (upload, counts) is the same in both runs: the difference is the steps.
    const double ms = 1e3 * (secondsFor(opt, image, uv, atlas, steps + 1) - secondsFor(opt, image, uv, atlas, 1)) / steps;
    cv::Mat iuv(h, w, CV_32FC3), bgr;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const cv::Vec2f t = uv.uv.at<cv::Vec2f>(y, x);
        iuv.at<cv::Vec3f>(y, x) = cv::Vec3f(uv.part.at<uint8_t>(y, x), t[0], t[1]);
      }
    cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
    writeFloatNpy(dir / "image.npy", bgr);
    writeFloatNpy(dir / "iuv.npy", iuv);
    const double torch = torchMsPerStep(dir, std::max(2, steps / 4));
    const std::string size = std::to_string(w) + "x" + std::to_string(h);
    if (torch > 0)
      std::printf("%-11s %12.2f %12.2f %7.1fx %18.1f\n", size.c_str(), ms, torch, torch / ms, w * h / ms * 1e-3);
    else
      std::printf("%-11s %12.2f %12s %8s %18.1f\n", size.c_str(), ms, "n/a", "", w * h / ms * 1e-3);
  }
  fs::remove_all(dir);
  return 0;
}
