// The generator's forward + backward per training step on the benchmark device (issue 14's
// steps/s): the paper preset (128 channels, 30 blocks, 7x7) and the CPU preset, on a batch of
// 32x32 crops, GFLOP/s against the FMA count of its convolutions.
//
//   build/tuv_bench_generator [--benchmark_filter=...] [--benchmark_format=json]
#include "benchmarks/bench_report.hpp"
#include "host/networks/generator.hpp"
#include "host/nn/init.hpp"

namespace tuv {
namespace {

struct Preset {
  const char* name;
  GeneratorShape shape;
  int batch;  // crops of one step: the paper's batch of 32 triplets is 96 crops; one frame each here
};
const Preset kPresets[] = {
    {"paper_b32", GeneratorShape::paper(), 32}, {"cpu_b24", GeneratorShape::cpu(), 24},  // 8 triplets
};
constexpr int kCrop = 32;

// 3 x 2 x multiply-adds of every convolution (forward, dx, dW).
double flopsPerStep(const Preset& p) {
  const GeneratorShape& s = p.shape;
  const double pixels = double(p.batch) * kCrop * kCrop, taps = double(s.kernel) * s.kernel;
  const double macs = taps * (s.inputChannels() * s.channels + 2.0 * s.blocks * s.channels * s.channels +
                              s.channels * s.outputChannels());
  return 3 * 2 * pixels * macs;
}

void stepBench(benchmark::State& state, const Preset& p) {
  Device& device = bench::benchDevice();
  TensorPool pool(device);
  Generator g(pool, p.shape, 1);
  Tensor x(pool, {p.batch, p.shape.inputChannels(), kCrop, kCrop}), out(pool, x.shape()), dOut(pool, x.shape());
  x.upload(heNormal(x.shape(), 1, 0, 2).data);
  dOut.upload(heNormal(x.shape(), 1, 0, 3).data);
  bench::timeManually(state, [&] {
    g.forward(x, out);
    g.backward(dOut, nullptr);
    device.queue().finish();
  });
  bench::rate(state, "GFLOP/s", flopsPerStep(p) * 1e-9);
  state.counters["steps/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace
}  // namespace tuv

int main(int argc, char** argv) {
  using namespace tuv;
  for (const Preset& p : kPresets)
    benchmark::RegisterBenchmark((std::string("generator_step/") + p.name).c_str(), stepBench, p)
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond)
        ->MinTime(p.shape.blocks > 10 ? 1e-3 : 2.0);  // the paper preset: one timed step
  return bench::runBenchmarks(argc, argv, [](const bench::RunSeconds&) {});
}
