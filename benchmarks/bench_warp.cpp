// Warp kernels (kernels/warp.cl) at three frame sizes, through the family's descriptor
// (tests/support/warp_routine.hpp), with cv::remap (bilinear, the same lookups on the same
// cores) as the baseline row measured in the same run.
//
//   build/tuv_bench_warp                       # console table, then the ratios
//   build/tuv_bench_warp --benchmark_out=warp.json --benchmark_out_format=json
//   TUV_DEVICES=gpu build/tuv_bench_warp       # on another device
//
// Times are wall-clock per call from enqueue to queue.finish() (what a caller waits for), on
// device-resident buffers; PoCL compiles at the first enqueue, so every case warms up first.
#include <cstdio>
#include <memory>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "benchmarks/bench_report.hpp"
#include "host/warp/warp.hpp"
#include "tests/support/warp_routine.hpp"

using namespace tuv;
using support::WarpDirection;
using support::WarpInputs;
using support::WarpRoutine;

namespace {
struct Size {
  int width, height;
  const char* name;
};
const Size kSizes[] = {{256, 256, "256x256"}, {720, 940, "720x940"}, {1920, 1080, "1920x1080"}};

const WarpInputs& inputs(const Size& s) {
  static std::map<std::string, std::unique_ptr<WarpInputs>> cache;
  auto& slot = cache[s.name];
  if (!slot) slot = std::make_unique<WarpInputs>(WarpRoutine::benchmarkInputs({s.width, s.height}));
  return *slot;
}

WarpKernels& warp() {
  static WarpKernels w(bench::benchDevice());
  return w;
}

void setCounters(benchmark::State& state, const Size& s, double bytes, double flops) {
  bench::rate(state, "Mpx/s", double(s.width) * s.height * 1e-6);
  bench::rate(state, "GB/s", bytes * 1e-9);
  bench::rate(state, "GFLOP/s", flops * 1e-9);
}

void kernelBench(benchmark::State& state, WarpRoutine routine, Size s) {
  const WarpInputs& in = inputs(s);
  WarpKernels& w = warp();
  routine.upload(w, in);
  bench::timeManually(state, [&] {
    routine.enqueue(w, in);
    bench::benchDevice().queue().finish();
  });
  setCounters(state, s, routine.bytes(in), routine.flops(in));
}

// Baseline: cv::remap, bilinear, float BGRA atlas -> float BGRA frame: the same lookups as gather.
void remapBench(benchmark::State& state, Size s) {
  const WarpInputs& in = inputs(s);
  cv::Mat mapX(s.height, s.width, CV_32F), mapY(s.height, s.width, CV_32F);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const cv::Point2f t = in.atlas.texelOf(in.uv.part.at<uint8_t>(y, x), in.uv.uv.at<cv::Vec2f>(y, x));
      mapX.at<float>(y, x) = t.x;
      mapY.at<float>(y, x) = t.y;
    }
  cv::Mat out;
  bench::timeManually(state, [&] { cv::remap(in.texture, out, mapX, mapY, cv::INTER_LINEAR, cv::BORDER_REPLICATE); });
  // Reads two floats of map and 4 texels of 16 B per pixel, writes 16 B; blends 4 x 4 values.
  setCounters(state, s, double(s.width) * s.height * (8 + 4 * 16 + 16), double(s.width) * s.height * 32);
}

// Each kernel's time against cv::remap at the same size.
void printRatios(const bench::RunSeconds& seconds) {
  std::printf("\nratio against cv::remap (bilinear, same input, same run; > 1 = faster than remap)\n");
  for (const Size& s : kSizes) {
    const auto base = seconds.find(std::string("remap_cv/") + s.name + "/manual_time");
    if (base == seconds.end()) continue;
    for (const char* k : {"gather", "splat"}) {
      const auto run = seconds.find(std::string(k) + "/" + s.name + "/manual_time");
      if (run != seconds.end()) std::printf("  %-8s %-10s %6.2fx\n", k, s.name, base->second / run->second);
    }
  }
  const DeviceInfo& d = bench::benchDevice().info();
  std::printf("device: %s (%s)\n", d.name.c_str(), d.platform.c_str());
}
}  // namespace

int main(int argc, char** argv) {
  const WarpRoutine gather{WarpDirection::Gather, Sampling::Bilinear, Background{}};
  const WarpRoutine splat{WarpDirection::Splat, Sampling::Bilinear, Background{}};
  for (const Size& s : kSizes) {
    const std::string size = std::string("/") + s.name;
    benchmark::RegisterBenchmark(("remap_cv" + size).c_str(), remapBench, s)
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond);
    for (const WarpRoutine& r : {gather, splat})
      benchmark::RegisterBenchmark((r.name() + size).c_str(), kernelBench, r, s)
          ->UseManualTime()
          ->Unit(benchmark::kMillisecond);
  }
  return bench::runBenchmarks(argc, argv, printRatios);
}
