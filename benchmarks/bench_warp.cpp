// Warp kernels (kernels/warp.cl) at three frame sizes, with cv::remap (bilinear, the same
// lookups on the same cores) as the baseline row measured in the same run.
//
//   build/tuv_bench_warp                       # console table, then the ratios
//   build/tuv_bench_warp --benchmark_out=warp.json --benchmark_out_format=json
//   TUV_DEVICES=gpu build/tuv_bench_warp       # on another device
//
// Times are wall-clock per call from enqueue to queue.finish() (what a caller waits for), on
// device-resident buffers; PoCL compiles at the first enqueue, so every case warms up first.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "benchmarks/bench_inputs.hpp"
#include "host/warp/warp.hpp"

using namespace tuv;

namespace {
struct Size {
  int width, height;
  const char* name;
};
const Size kSizes[] = {{256, 256, "256x256"}, {720, 940, "720x940"}, {1920, 1080, "1920x1080"}};

struct Input {
  AtlasLayout atlas = AtlasLayout::densePose(200);
  UvMap uv;
  cv::Mat image, texture;
  cv::Mat mapX, mapY;  // the same lookups as absolute atlas coordinates, for cv::remap
};

const Input& input(const Size& s) {
  static std::map<std::string, std::unique_ptr<Input>> cache;
  auto& slot = cache[s.name];
  if (slot) return *slot;
  slot = std::make_unique<Input>();
  Input& in = *slot;
  in.uv = bench::blockUvMap(s.width, s.height);
  in.mapX.create(s.height, s.width, CV_32F);
  in.mapY.create(s.height, s.width, CV_32F);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const cv::Vec2f t = in.uv.uv.at<cv::Vec2f>(y, x);
      const cv::Rect r = in.atlas.tileRect(in.uv.part.at<uint8_t>(y, x));
      in.mapX.at<float>(y, x) = r.x + t[0] * (in.atlas.tile - 1);
      in.mapY.at<float>(y, x) = r.y + (1 - t[1]) * (in.atlas.tile - 1);
    }
  in.texture = bench::patternedAtlas(in.atlas.tile);
  in.image = gatherReference(in.uv, in.texture, in.atlas, Sampling::Bilinear);
  return in;
}

Device& device() {
  static auto devices = openDevices(effectiveDeviceSpec(""));
  return *devices[0];
}

WarpKernels& warp() {
  static WarpKernels w(device());
  return w;
}

template <class F>
void timeManually(benchmark::State& state, F call) {
  call();  // warm-up: kernel compilation, buffer allocation
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    call();
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
}

void setCounters(benchmark::State& state, const Size& s, double bytes) {
  const double px = double(s.width) * s.height;
  state.counters["Mpx/s"] = benchmark::Counter(px * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["GB/s"] = benchmark::Counter(bytes * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}

void gatherBench(benchmark::State& state, Size s) {
  const Input& in = input(s);
  WarpKernels& w = warp();
  w.uploadUv(in.uv);
  w.uploadTexture(in.texture);
  timeManually(state, [&] {
    w.enqueueGather(in.atlas, Sampling::Bilinear, Background{});
    device().queue().finish();
  });
  setCounters(state, s, WarpTraffic::gatherBytes(in.uv.part.total(), in.uv.validCount(), Sampling::Bilinear));
}

void splatBench(benchmark::State& state, Size s) {
  const Input& in = input(s);
  WarpKernels& w = warp();
  w.uploadUv(in.uv);
  w.uploadImage(in.image);
  timeManually(state, [&] {
    w.enqueueSplat(in.atlas, Sampling::Bilinear);
    device().queue().finish();
  });
  setCounters(state, s,
              WarpTraffic::splatBytes(in.uv.part.total(), in.uv.validCount(), in.atlas.size().area(), Sampling::Bilinear));
}

// Baseline: cv::remap, bilinear, float BGRA atlas -> float BGRA frame: the same lookups as gather.
void remapBench(benchmark::State& state, Size s) {
  const Input& in = input(s);
  cv::Mat out;
  timeManually(state, [&] { cv::remap(in.texture, out, in.mapX, in.mapY, cv::INTER_LINEAR, cv::BORDER_REPLICATE); });
  // Reads two floats of map and 4 texels of 16 B per pixel, writes 16 B.
  setCounters(state, s, double(s.width) * s.height * (8 + 4 * 16 + 16));
}

// Prints, after the table, each kernel's time against cv::remap at the same size.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    // Plain runs, or the median when repetitions are asked for.
    for (const auto& r : runs) {
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      if ((r.run_type == Run::RT_Iteration || median) && r.iterations > 0)
        seconds_[r.run_name.str()] = r.real_accumulated_time / r.iterations;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    std::printf("\nratio against cv::remap (bilinear, same input, same run; > 1 = faster than remap)\n");
    for (const Size& s : kSizes) {
      const std::string base = std::string("remap_cv/") + s.name + "/manual_time";
      if (!seconds_.count(base)) continue;
      for (const char* k : {"gather", "splat"}) {
        const std::string name = std::string(k) + "/" + s.name + "/manual_time";
        if (seconds_.count(name))
          std::printf("  %-8s %-10s %6.2fx\n", k, s.name, seconds_[base] / seconds_[name]);
      }
    }
    std::printf("device: %s (%s)\n", device().info().name.c_str(), device().info().platform.c_str());
  }

 private:
  std::map<std::string, double> seconds_;
};
}  // namespace

int main(int argc, char** argv) {
  for (const Size& s : kSizes) {
    benchmark::RegisterBenchmark((std::string("remap_cv/") + s.name).c_str(), remapBench, s)->UseManualTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((std::string("gather/") + s.name).c_str(), gatherBench, s)->UseManualTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((std::string("splat/") + s.name).c_str(), splatBench, s)->UseManualTime()->Unit(benchmark::kMillisecond);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  bool console = true;
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]).rfind("--benchmark_format=", 0) == 0 && std::string(argv[i]) != "--benchmark_format=console")
      console = false;
  RatioReporter ratios;
  benchmark::RunSpecifiedBenchmarks(console ? &ratios : nullptr);
  benchmark::Shutdown();
  return 0;
}
