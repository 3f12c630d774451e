// Conv2d forward + backward (dx, dW, db) on the benchmark device, both paths (packed GEMM and
// clBLAST), against PyTorch on the CPU (benchmarks/reference/conv_torch.py, Debian's
// python3-torch) with as many threads as the device has compute units, measured in the same
// run; plus the GEMMs the convolution makes, in clBLAST's SGEMM and the packed kernel, and the
// device's FMA peak from a simple loop, so that every rate can be read against the limit.
//
//   build/tuv_bench_conv [--benchmark_filter=...] [--benchmark_format=json]
// Shapes: the paper's generator layer (128 -> 128, 7x7, 32x32, batch 32) and a CPU preset
// (32 -> 32, 3x3, 32x32, batch 32).
#include "benchmarks/bench_report.hpp"
#include "host/nn/conv2d.hpp"
#include "host/nn/gemm.hpp"
#include "host/nn/init.hpp"

#include <clblast.h>

namespace tuv {
namespace {

struct ConvCase {
  const char* name;
  Conv2dShape shape;
  int batch, size;
  // Multiply-adds x 2 of the forward; the backward's dW and dx are as many again each.
  double flopsPerPass() const {
    const double plane = double(shape.outputSize(size)) * shape.outputSize(size);
    return 3 * 2.0 * batch * shape.outChannels * plane * shape.columnRows();
  }
};
const ConvCase kCases[] = {
    {"paper_g_128x128_7x7_32x32_b32", {128, 128, 7, 1, 3, true}, 32, 32},
    {"cpu_32x32_3x3_32x32_b32", {32, 32, 3, 1, 1, true}, 32, 32},
};

std::vector<float> noise(size_t n, uint64_t seed) { return heNormal({int64_t(n)}, 1, 0, seed).data; }

void convBench(benchmark::State& state, const ConvCase& c, ConvAlgorithm algorithm) {
  Device& device = bench::benchDevice();
  TensorPool pool(device);
  Conv2d conv(pool, c.shape, {algorithm});
  conv.initialise(1, 0.2);
  Tensor x(pool, {c.batch, c.shape.inChannels, c.size, c.size});
  x.upload(noise(x.count(), 2));
  Tensor y(pool, conv.outputShape(x)), dy(pool, y.shape()), dx(pool, x.shape());
  dy.upload(noise(dy.count(), 3));
  bench::timeManually(state, [&] {
    conv.forward(x, y);
    conv.backward(x, dy, &dx);
    device.queue().finish();
  });
  bench::rate(state, "GFLOP/s", c.flopsPerPass() * 1e-9);
}

// PyTorch's forward + backward, its own median time reported as the time.
void torchBench(benchmark::State& state, const ConvCase& c) {
  const unsigned threads = bench::benchDevice().info().computeUnits;
  const double ms = bench::pythonReference(
      "conv_torch.py",
      "--batch " + std::to_string(c.batch) + " --in " + std::to_string(c.shape.inChannels) + " --out " +
          std::to_string(c.shape.outChannels) + " --kernel " + std::to_string(c.shape.kernel) + " --size " +
          std::to_string(c.size) + " --threads " + std::to_string(threads),
      "ms_per_pass");
  for (auto _ : state) {
    if (ms <= 0) {
      state.SkipWithError("PyTorch reference unavailable (python3-torch)");
      break;
    }
    state.SetIterationTime(ms * 1e-3);
  }
  bench::rate(state, "GFLOP/s", c.flopsPerPass() * 1e-9);
}

// The forward's GEMM of one chunk: Co x (images x pixels) x C K K.
struct GemmSize {
  int64_t m, n, k;
};
GemmSize forwardGemm(const ConvCase& c, int images) {
  const int64_t plane = int64_t(c.shape.outputSize(c.size)) * c.shape.outputSize(c.size);
  return {c.shape.outChannels, images * plane, c.shape.columnRows()};
}

void clblastGemmBench(benchmark::State& state, GemmSize s) {
  Device& device = bench::benchDevice();
  TensorPool pool(device);
  Tensor a(pool, {s.m * s.k}), b(pool, {s.k * s.n}), c(pool, {s.m * s.n});
  a.upload(noise(a.count(), 4));
  b.upload(noise(b.count(), 5));
  cl_command_queue q = device.queue()();
  bench::timeManually(state, [&] {
    const auto status =
        clblast::Gemm<float>(clblast::Layout::kRowMajor, clblast::Transpose::kNo, clblast::Transpose::kNo, s.m, s.n,
                             s.k, 1.0f, a.buffer()(), 0, s.k, b.buffer()(), 0, s.n, 0.0f, c.buffer()(), 0, s.n, &q);
    if (status != clblast::StatusCode::kSuccess) state.SkipWithError("clBLAST Gemm failed");
    device.queue().finish();
  });
  bench::rate(state, "GFLOP/s", 2.0 * s.m * s.n * s.k * 1e-9);
}

// The packed multiply alone (operands packed once, outside the timing).
void packedGemmBench(benchmark::State& state, GemmSize s) {
  Device& device = bench::benchDevice();
  TensorPool pool(device);
  PackedGemm gemm(pool);
  Tensor a(pool, {s.m * s.k}), b(pool, {s.k * s.n}), c(pool, {s.m * s.n});
  a.upload(noise(a.count(), 4));
  b.upload(noise(b.count(), 5));
  Tensor pa(pool, {int64_t(PackedGemm::packedRows(s.m, s.k))}), pb(pool, {int64_t(PackedGemm::packedPanels(s.k, s.n))});
  gemm.packRows(MatrixView::rowMajor(a.buffer(), s.k), s.m, s.k, pa);
  gemm.packPanels(MatrixView::rowMajor(b.buffer(), s.n), s.k, s.n, pb);
  bench::timeManually(state, [&] {
    gemm.multiply(s.m, s.n, s.k, pa, pb, MatrixView::rowMajor(c.buffer(), s.n), nullptr, false);
    device.queue().finish();
  });
  bench::rate(state, "GFLOP/s", 2.0 * s.m * s.n * s.k * 1e-9);
}

// The device's single-precision FMA peak: independent 16-wide FMA chains, no memory traffic.
const char* kPeakSource = R"(
kernel void fma_peak(global float* out, int iterations) {
  float16 a[12];
  for (int i = 0; i < 12; ++i) a[i] = (float16)(get_global_id(0) + i);
  const float16 m = (float16)(0.999f), c = (float16)(0.001f);
  for (int k = 0; k < iterations; ++k)
#pragma unroll
    for (int i = 0; i < 12; ++i) a[i] = fma(a[i], m, c);
  float16 s = (float16)(0.0f);
  for (int i = 0; i < 12; ++i) s += a[i];
  out[get_global_id(0)] = s.s0 + s.sf;
})";

void peakBench(benchmark::State& state) {
  Device& device = bench::benchDevice();
  cl::Program program(device.context(), kPeakSource);
  program.build({device.device()});
  cl::Kernel kernel(program, "fma_peak");
  const size_t items = 64 * std::max(1u, device.info().computeUnits);
  const int iterations = 1 << 16;
  cl::Buffer out(device.context(), CL_MEM_WRITE_ONLY, items * sizeof(float));
  setArgs(kernel, out, iterations);
  bench::timeManually(state, [&] {
    device.queue().enqueueNDRangeKernel(kernel, cl::NullRange, cl::NDRange(items), cl::NDRange(1));
    device.queue().finish();
  });
  bench::rate(state, "GFLOP/s", 2.0 * 16 * 12 * double(iterations) * items * 1e-9);
}

void printComparison(const bench::RunSeconds& seconds) {
  const Device& device = bench::benchDevice();
  std::printf(
      "\nConv2d forward + backward (dx, dW, db), GFLOP/s; device: %s (%u compute units), PyTorch with as "
      "many threads\n",
      device.info().name.c_str(), device.info().computeUnits);
  const auto peak = seconds.find("fma_peak/manual_time");
  std::printf("%-32s %8s %8s %8s %14s\n", "shape", "packed", "clblast", "torch", "packed/torch");
  for (const ConvCase& c : kCases) {
    auto rateOf = [&](const std::string& run) {
      const auto it = seconds.find(run);
      return it == seconds.end() ? 0.0 : c.flopsPerPass() * 1e-9 / it->second;
    };
    const std::string name = c.name;
    const double packed = rateOf("conv_packed/" + name + "/manual_time");
    const double clblast = rateOf("conv_clblast/" + name + "/iterations:1/manual_time");
    const double torch = rateOf("conv_torch/" + name + "/iterations:1/manual_time");
    std::printf("%-32s %8.1f %8.1f %8.1f %13.2fx\n", c.name, packed, clblast, torch, torch > 0 ? packed / torch : 0.0);
  }
  if (peak != seconds.end())
    std::printf("FMA peak of the device: %.1f GFLOP/s\n",
                2.0 * 16 * 12 * (1 << 16) * 64 * std::max(1u, device.info().computeUnits) * 1e-9 / peak->second);
}

}  // namespace
}  // namespace tuv

int main(int argc, char** argv) {
  using namespace tuv;
  benchmark::RegisterBenchmark("fma_peak", peakBench)->UseManualTime()->Unit(benchmark::kMillisecond);
  for (const ConvCase& c : kCases) {
    const std::string name = c.name;
    benchmark::RegisterBenchmark(("conv_packed/" + name).c_str(), convBench, c, ConvAlgorithm::Packed)
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("conv_clblast/" + name).c_str(), convBench, c, ConvAlgorithm::ClBlast)
        ->UseManualTime()
        ->Iterations(1)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("conv_torch/" + name).c_str(), torchBench, c)
        ->UseManualTime()
        ->Iterations(1)
        ->Unit(benchmark::kMillisecond);
    const GemmSize g = forwardGemm(c, 1);
    const std::string gemmName = std::to_string(g.m) + "x" + std::to_string(g.n) + "x" + std::to_string(g.k);
    benchmark::RegisterBenchmark(("sgemm_clblast/" + gemmName).c_str(), clblastGemmBench, g)
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("sgemm_packed/" + gemmName).c_str(), packedGemmBench, g)
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond);
  }
  return bench::runBenchmarks(argc, argv, printComparison);
}
