// One UV-optimization step (gradient through both paths + smoothness + Adam update) at
// 256x256, 720x940 and 1024x1024 (atlas N = 200, every pixel foreground), through the family's
// descriptor (tests/support/uvopt_routine.hpp), beside the same objective and step in PyTorch
// on the CPU (benchmarks/reference/uvopt_torch.py, Debian's python3-torch), measured in the
// same run on the same cores.
//
//   build/tuv_bench_uvopt [steps] [--benchmark_...]   (TUV_DEVICES picks the device; PyTorch
//                                                       times max(2, steps / 4) steps, default 20)
//
// The device step is timed from enqueue to queue.finish() on device-resident buffers, after a
// warm-up step; the PyTorch row is one run of the script, which warms up and times itself.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include <unistd.h>
#include <opencv2/imgproc.hpp>

#include "benchmarks/bench_report.hpp"
#include "host/io/iuv_io.hpp"
#include "tests/support/uvopt_routine.hpp"

using namespace tuv;
using support::UvOptInputs;
using support::UvOptRoutine;
namespace fs = std::filesystem;

namespace {
const std::pair<int, int> kSizes[] = {{256, 256}, {720, 940}, {1024, 1024}};
int torchSteps = 5;  // max(2, steps / 4)

std::string sizeName(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

UvOptimizer& optimizer() {
  static UvOptimizer opt(bench::benchDevice());
  return opt;
}

void stepBench(benchmark::State& state, int w, int h) {
  const UvOptInputs in = UvOptRoutine::benchmarkInputs({w, h});
  UvOptimizer& opt = optimizer();
  const OptimizeParams params;  // Adam at the default rate
  UvOptRoutine::load(opt, in, params);
  int t = 0;
  bench::timeManually(state, [&] {
    UvOptRoutine::enqueueStep(opt, params, ++t);
    bench::benchDevice().queue().finish();
  });
  bench::rate(state, "fg Mpx*steps/s", cv::countNonZero(in.problem.part) * 1e-6);
  bench::rate(state, "GB/s", UvOptRoutine::bytesPerStep(in) * 1e-9);
  bench::rate(state, "GFLOP/s", UvOptRoutine::flopsPerStep(in) * 1e-9);
}

// ms per step of the PyTorch reference on the same inputs, or a negative number when it
// cannot run.
double torchMsPerStep(const UvOptInputs& in, int steps) {
  const fs::path dir = fs::temp_directory_path() / ("tuv-bench-uvopt-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const UvMap uv = fromTexelPositions(in.positions, in.problem.part, in.problem.atlas.tile);
  cv::Mat iuv(uv.height(), uv.width(), CV_32FC3), bgr;
  for (int y = 0; y < uv.height(); ++y)
    for (int x = 0; x < uv.width(); ++x) {
      const cv::Vec2f t = uv.uv.at<cv::Vec2f>(y, x);
      iuv.at<cv::Vec3f>(y, x) = cv::Vec3f(uv.part.at<uint8_t>(y, x), t[0], t[1]);
    }
  cv::cvtColor(in.problem.image, bgr, cv::COLOR_BGRA2BGR);
  writeFloatNpy(dir / "image.npy", bgr);
  writeFloatNpy(dir / "iuv.npy", iuv);
  const double ms = bench::pythonReference("uvopt_torch.py",
                                           "--image " + (dir / "image.npy").string() + " --iuv " +
                                               (dir / "iuv.npy").string() + " --steps " + std::to_string(steps),
                                           "ms_per_step");
  fs::remove_all(dir);
  return ms;
}

// Baseline row: one run of the PyTorch script, its own per-step time reported as the time.
void torchBench(benchmark::State& state, int w, int h) {
  const double ms = torchMsPerStep(UvOptRoutine::benchmarkInputs({w, h}), torchSteps);
  for (auto _ : state) {
    if (ms <= 0) {
      state.SkipWithError("PyTorch reference unavailable (python3-torch, python3-numpy)");
      break;
    }
    state.SetIterationTime(ms * 1e-3);
  }
}

void printComparison(const bench::RunSeconds& seconds) {
  std::printf("\none optimization step (image + smoothness terms, Adam), every pixel foreground, atlas N = 200\n");
  std::printf("device: %s; PyTorch %s threads\n", bench::benchDevice().info().name.c_str(), "all CPU");
  std::printf("%-11s %12s %12s %8s %18s\n", "size", "tuv ms/step", "torch ms/step", "ratio", "fg Mpx*steps/s (tuv)");
  for (const auto& [w, h] : kSizes) {
    const std::string size = sizeName(w, h);
    const auto tuv = seconds.find("uvopt_step/" + size + "/manual_time");
    if (tuv == seconds.end()) continue;
    const auto torch = seconds.find("uvopt_torch/" + size + "/iterations:1/manual_time");
    const double ms = 1e3 * tuv->second;
    if (torch != seconds.end())
      std::printf("%-11s %12.2f %12.2f %7.1fx %18.1f\n", size.c_str(), ms, 1e3 * torch->second,
                  torch->second / tuv->second, w * h / ms * 1e-3);
    else
      std::printf("%-11s %12.2f %12s %8s %18.1f\n", size.c_str(), ms, "n/a", "", w * h / ms * 1e-3);
  }
}
}  // namespace

int main(int argc, char** argv) {
  // An optional first argument: the number of steps (PyTorch times a quarter of them).
  if (argc > 1 && std::string(argv[1]).find_first_not_of("0123456789") == std::string::npos) {
    torchSteps = std::max(2, std::atoi(argv[1]) / 4);
    for (int i = 1; i + 1 < argc; ++i) argv[i] = argv[i + 1];
    --argc;
  }
  for (const auto& [w, h] : kSizes) {
    benchmark::RegisterBenchmark(("uvopt_step/" + sizeName(w, h)).c_str(), stepBench, w, h)
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("uvopt_torch/" + sizeName(w, h)).c_str(), torchBench, w, h)
        ->UseManualTime()
        ->Iterations(1)
        ->Unit(benchmark::kMillisecond);
  }
  return bench::runBenchmarks(argc, argv, printComparison);
}
