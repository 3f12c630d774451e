// UV extension per frame: a synthetic 256x256 skirt frame and the official 720x940 sample
// (when ../shared/data is there; else a synthetic 720x940 frame). Counters: the time split into
// labelling (wall), extrapolation and solve (CPU seconds summed over threads), points added and
// solver iterations per point. Baseline row: the same frame with one thread.
//
//   build/tuv_bench_extend [--benchmark_out=extend.json --benchmark_out_format=json]
#include <benchmark/benchmark.h>

#include <filesystem>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "host/io/frames.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/pipeline/extend_job.hpp"
#include "host/synth/synth.hpp"

using namespace tuv;
namespace fs = std::filesystem;

namespace {
struct Case {
  UvMap raw;
  cv::Mat mask;
};

Case synthetic(int w, int h) {
  SynthParams p;
  p.width = w;
  p.height = h;
  const SynthFrame f = SynthScene(p).frame(5);
  return {f.raw, f.mask()};
}

Case officialSample() {
  const fs::path dir = fs::path(TUV_SOURCE_DIR) / ".." / "shared" / "data" / "temporaluv-sample" / "setup_densepose";
  if (!fs::exists(dir / "img.png")) return synthetic(720, 940);
  const cv::Mat img = readImage(dir / "img.png");
  MaskOptions alpha;
  alpha.background = "alpha";
  Case c{readIuv(dir / "IUV_raw.png"), computeMask(img, "img", "", alpha)};
  std::vector<cv::Mat> ch;
  cv::split(img, ch);
  c.raw.part.setTo(0, (ch[0] | ch[1] | ch[2]) == 0);  // as --black-raw-is-spill
  return c;
}

void extendBench(benchmark::State& state, const Case* c, int threads) {
  const int before = cv::getNumThreads();
  cv::setNumThreads(threads);
  ExtendStats s;
  for (auto _ : state) benchmark::DoNotOptimize(extendUv(c->raw, c->mask, cv::Mat(), ExtendParams{}, &s));
  cv::setNumThreads(before);
  state.counters["points"] = static_cast<double>(s.pointsAdded);
  state.counters["iter/point"] = s.meanIterations;
  state.counters["label_ms"] = 1e3 * s.labelSeconds;
  state.counters["extrap_cpu_ms"] = 1e3 * s.extrapolateSeconds;
  state.counters["solve_cpu_ms"] = 1e3 * s.solveSeconds;
}
}  // namespace

int main(int argc, char** argv) {
  static const Case small = synthetic(256, 256);
  static const Case sample = officialSample();
  const int cores = cv::getNumThreads();
  for (const auto& [name, c] : {std::pair{"synthetic_256x256", &small}, std::pair{"official_720x940", &sample}}) {
    benchmark::RegisterBenchmark((std::string("extend/") + name + "/1_thread").c_str(), extendBench, c, 1)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    benchmark::RegisterBenchmark((std::string("extend/") + name + "/" + std::to_string(cores) + "_threads").c_str(),
                                 extendBench, c, cores)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
