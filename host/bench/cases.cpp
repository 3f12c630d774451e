#include "host/bench/cases.hpp"

#include <fstream>
#include <map>
#include <set>
#include <thread>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "host/bench/uvopt_routine.hpp"
#include "host/bench/warp_routine.hpp"
#include "host/core/errors.hpp"
#include "host/core/files.hpp"
#include "host/core/process.hpp"
#include "host/extend/extend.hpp"
#include "host/io/iuv_io.hpp"
#include "host/networks/generator.hpp"
#include "host/nn/conv2d.hpp"
#include "host/nn/init.hpp"
#include "host/relocate/relocation.hpp"
#include "host/synth/synth.hpp"
#include "host/texture/texture.hpp"

namespace tuv {
const char* uvoptTorchSource();  // host/bench/uvopt_torch.py, embedded by CMake
const char* convTorchSource();   // host/bench/conv_torch.py

namespace bench {
namespace {

struct FrameSize {
  int width, height;
  std::string name() const { return std::to_string(width) + "x" + std::to_string(height); }
};
const FrameSize kSizes[] = {{256, 256}, {720, 940}, {1920, 1080}};

// Runs an embedded PyTorch script with pythonInterpreter(): the
// seconds on its "<key> <milliseconds>" line and the spread on its "spread <s>" line into `p`,
// or in p.skipped why it could not run.
void pythonBaseline(const char* source, const std::vector<std::string>& arguments, const std::string& key,
                    const ScratchFolder& scratch, Prepared& p) {
  const fs::path script = scratch.path / "baseline.py", log = scratch.path / "baseline.log";
  writeFileAtomic(script, source);
  std::vector<std::string> argv{pythonInterpreter(), script.string()};
  argv.insert(argv.end(), arguments.begin(), arguments.end());
  int status = 1;
  try {
    status = runProcess(argv, log);
  } catch (const Error& e) {
    p.skipped = e.what();
    return;
  }
  std::ifstream in(log);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(key + " ", 0) == 0) p.seconds = std::atof(line.c_str() + key.size() + 1) * 1e-3;
    if (line.rfind("spread ", 0) == 0) p.spread = std::atof(line.c_str() + 7);
  }
  if (p.seconds > 0) return;
  p.skipped = status != 0 && lastLineOf(log).find("No module named") != std::string::npos
                  ? "PyTorch missing (apt-get install python3-torch)"
                  : "the PyTorch baseline failed: " + lastLineOf(log);
}

// ---------------------------------------------------------------- warp: gather and splat
Work warpWork(const WarpRoutine& r, const WarpInputs& in) {
  return {double(in.uv.size().area()), r.bytes(in), r.flops(in)};
}

Prepared warpKernel(WarpRoutine routine, FrameSize s, Device* device) {
  auto in = std::make_shared<WarpInputs>(WarpRoutine::benchmarkInputs({s.width, s.height}));
  auto warp = std::make_shared<WarpKernels>(*device);
  routine.upload(*warp, *in);
  return {[routine, in, warp, device] {
            routine.enqueue(*warp, *in);
            device->queue().finish();
          },
          warpWork(routine, *in)};
}

// cv::remap, bilinear, float BGRA atlas -> frame: the same lookups as gather on the same cores.
Prepared remapBaseline(FrameSize s) {
  const WarpInputs in = WarpRoutine::benchmarkInputs({s.width, s.height});
  auto mapX = std::make_shared<cv::Mat>(s.height, s.width, CV_32F),
       mapY = std::make_shared<cv::Mat>(s.height, s.width, CV_32F);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const cv::Point2f t = in.atlas.texelOf(in.uv.part.at<uint8_t>(y, x), in.uv.uv.at<cv::Vec2f>(y, x));
      mapX->at<float>(y, x) = t.x;
      mapY->at<float>(y, x) = t.y;
    }
  auto texture = std::make_shared<cv::Mat>(in.texture);
  auto out = std::make_shared<cv::Mat>();
  const double pixels = double(s.width) * s.height;
  // Reads two floats of map and 4 texels of 16 B a pixel, writes 16 B; blends 4 x 4 values.
  return {[=] { cv::remap(*texture, *out, *mapX, *mapY, cv::INTER_LINEAR, cv::BORDER_REPLICATE); },
          {pixels, pixels * (8 + 4 * 16 + 16), pixels * 32}};
}

// splat's C++ reference (host/warp/warp_reference.cpp), one thread.
Prepared splatBaseline(FrameSize s) {
  const WarpRoutine splat{WarpDirection::Splat, Sampling::Bilinear, {}};
  auto in = std::make_shared<WarpInputs>(WarpRoutine::benchmarkInputs({s.width, s.height}));
  return {[in] { splatReference(in->image, in->uv, in->atlas, Sampling::Bilinear); }, warpWork(splat, *in)};
}

// ---------------------------------------------------------------- UV optimization
Prepared uvoptStep(FrameSize s, Device* device) {
  auto in = std::make_shared<UvOptInputs>(UvOptRoutine::benchmarkInputs({s.width, s.height}));
  auto opt = std::make_shared<UvOptimizer>(*device);
  const OptimizeParams params;  // Adam at the default rate
  UvOptRoutine::load(*opt, *in, params);
  auto t = std::make_shared<int>(0);
  return {
      [=] {
        UvOptRoutine::enqueueStep(*opt, params, ++*t);
        device->queue().finish();
      },
      {double(cv::countNonZero(in->problem.part)), UvOptRoutine::bytesPerStep(*in), UvOptRoutine::flopsPerStep(*in)}};
}

// Rows that come out of one measurement (the UV step's passes, relocation's steps): each part's
// time over several calls, measured once for all the parts of a case and again when a part's
// time was already taken (the next --rounds round). The suite prepares its cases one at a
// time on one thread, one suite a process: the map needs no lock, and its keys (a device's
// address and a size) mean the same device throughout.
struct PartTimes {
  std::map<std::string, std::vector<double>> seconds;  // by part, one a call
  std::set<std::string> taken;
  double pixels = 0;
};

Prepared partRow(const std::string& key, const std::string& part, const std::function<PartTimes()>& measure) {
  static std::map<std::string, PartTimes> measured;
  PartTimes& m = measured[key];
  if (m.seconds.empty() || m.taken.count(part)) m = measure();
  m.taken.insert(part);
  Prepared p;
  p.work = {m.pixels, 0, 0};
  const auto times = m.seconds.find(part);
  if (times == m.seconds.end()) {
    p.skipped = "no " + part + " was measured";
    return p;
  }
  const Timing t = timingOf(times->second);
  p.seconds = t.seconds;
  p.spread = t.spread;
  p.fastest = t.fastest;
  p.repetitions = t.repetitions;
  return p;
}

double eventSeconds(const cl::Event& e) {
  return 1e-9 *
         double(e.getProfilingInfo<CL_PROFILING_COMMAND_END>() - e.getProfilingInfo<CL_PROFILING_COMMAND_START>());
}

// The splat's two kernels alone: the atomic accumulation and the resolve over the whole atlas.
PartTimes splatPassTimes(FrameSize s, Device& device, int calls) {
  const WarpRoutine splat{WarpDirection::Splat, Sampling::Bilinear, {}};
  const WarpInputs in = WarpRoutine::benchmarkInputs({s.width, s.height});
  WarpKernels warp(device);
  splat.upload(warp, in);
  PartTimes p;
  p.pixels = warpWork(splat, in).pixels;
  for (int call = 0; call <= calls; ++call) {  // the first untimed
    cl::Event accumulate;
    const cl::Event resolve = warp.enqueueSplat(in.atlas, Sampling::Bilinear, &accumulate);
    device.queue().finish();
    if (call == 0) continue;
    p.seconds["splat_accumulate"].push_back(eventSeconds(accumulate));
    p.seconds["splat_resolve"].push_back(eventSeconds(resolve));
  }
  return p;
}

// Each pass of the UV step alone: its kernel's own time (the queue's profiling events).
PartTimes uvoptPassTimes(FrameSize s, Device& device, int calls) {
  const UvOptInputs in = UvOptRoutine::benchmarkInputs({s.width, s.height});
  UvOptimizer opt(device);
  const OptimizeParams params;
  UvOptRoutine::load(opt, in, params);
  PartTimes p;
  p.pixels = cv::countNonZero(in.problem.part);
  for (int t = 1; t <= calls + 1; ++t) {  // the first untimed
    const auto passes = opt.enqueueStepPasses(params, t);
    device.queue().finish();
    for (const auto& [name, event] : passes)
      if (t > 1) p.seconds[name].push_back(eventSeconds(event));
  }
  return p;
}

// The same objective and Adam step in PyTorch on the CPU (host/bench/uvopt_torch.py).
Prepared uvoptTorch(FrameSize s, int steps) {
  const UvOptInputs in = UvOptRoutine::benchmarkInputs({s.width, s.height});
  ScratchFolder scratch("tuv-bench");
  cv::Mat bgr;
  cv::cvtColor(in.problem.image, bgr, cv::COLOR_BGRA2BGR);
  writeFloatNpy(scratch.path / "image.npy", bgr);
  writeIuvNpy(scratch.path / "iuv.npy", fromPixelTilePositions(in.positions, in.problem.part, in.problem.atlas.tile));
  Prepared p;
  p.work = {double(cv::countNonZero(in.problem.part)), UvOptRoutine::bytesPerStep(in), UvOptRoutine::flopsPerStep(in)};
  pythonBaseline(uvoptTorchSource(),
                 {"--image", (scratch.path / "image.npy").string(), "--iuv", (scratch.path / "iuv.npy").string(),
                  "--steps", std::to_string(steps)},
                 "ms_per_step", scratch, p);
  return p;
}

// ---------------------------------------------------------------- extension and relocation (CPU)
SynthParams synthAt(FrameSize s) {
  SynthParams p;
  p.width = s.width;
  p.height = s.height;
  return p;
}

// Runs `call` with OpenCV's thread pool at `threads` (0: as it was).
std::function<void()> withThreads(int threads, std::function<void()> call) {
  if (threads == 0) return call;
  return [threads, call] {
    const int before = cv::getNumThreads();
    cv::setNumThreads(threads);
    call();
    cv::setNumThreads(before);
  };
}

// Flops of one spring in one iteration of a point's solve, counted from solvers/mass_spring.cpp:
// its residual with two-derivative jets (about 32), its share of TinySolver's J^T J and J^T r (10)
// and of the trial step's residual (8). The labelling and the extrapolation are not counted.
constexpr double kFlopsPerSpringTerm = 50;

Prepared extendFrame(FrameSize s, int threads) {
  const SynthFrame f = SynthScene(synthAt(s)).frame(5);
  auto raw = std::make_shared<UvMap>(f.raw);
  auto mask = std::make_shared<cv::Mat>(f.mask());
  ExtendStats stats;  // the work, from one solve (the same every call: the solves are deterministic)
  extendUv(*raw, *mask, cv::Mat(), ExtendParams{}, &stats);
  return {withThreads(threads, [raw, mask] { extendUv(*raw, *mask, cv::Mat(), ExtendParams{}, nullptr); }),
          {double(cv::countNonZero(*mask)), 0, kFlopsPerSpringTerm * double(stats.springTerms)}};
}

// One frame's texture (from its raw UVs) and the first frame's (from the true UVs): what
// relocation relates, as relocate does.
struct RelocateInputs {
  AtlasLayout atlas;
  cv::Mat t, o;
  std::vector<float> scales;
  double texels = 0;
};

std::shared_ptr<RelocateInputs> relocateInputs(FrameSize s, Device& device) {
  const SynthScene scene(synthAt(s));
  auto in = std::make_shared<RelocateInputs>();
  in->atlas = scene.atlas();
  const SynthFrame first = scene.frame(0), later = scene.frame(6);
  WarpKernels warp(device);  // for the inputs only
  auto textureOf = [&](const SynthFrame& f, const UvMap& uv) {
    const cv::Mat image = warp.gather(f.truth, scene.texture(), in->atlas, Sampling::Bilinear);
    return denseTexture(warp, image, uv, in->atlas);
  };
  in->t = textureOf(later, later.raw);
  in->o = textureOf(first, first.truth);
  in->scales = texelsPerPixel(later.raw, in->atlas);
  cv::Mat alpha;
  cv::extractChannel(in->t, alpha, 3);
  in->texels = cv::countNonZero(alpha > 0);
  return in;
}

// Flops of relocation per texel, estimated from its algorithms at the default parameters (the
// texels of T_t; the flow also sees the tiles' margins, so these are lower bounds):
// Farneback's flow at 3 levels (a third more pixels than the finest), polynomial expansion of
// both textures with 11-tap separable filters (2 x 200) and 3 iterations of the matrix update,
// the 5-tap blur of its 5 channels and the 2 x 2 solve (3 x 145): about 1,100. The colour check:
// 10. Patch matching, for each texel the flow and check left without a correspondence: 33 patch
// costs (the prior, then 4 sweeps of 2 propagations and 6 random tries) of 7 x 7 texels x 3
// colours x 3 flops: about 15,000.
constexpr double kFlowFlopsPerTexel = 1100, kCheckFlopsPerTexel = 10, kMatchFlopsPerTexel = 15000;

// Flow + colour check + patch matching of the frame's texture against the first's.
Prepared relocateFrame(FrameSize s, int threads, Device* device) {
  const auto in = relocateInputs(s, *device);
  RelocateStats stats;  // the texels each step saw, from one run (deterministic)
  relocate(in->t, in->o, in->atlas, RelocateParams{}, in->scales, &stats);
  const double texels = double(stats.texels), matched = double(stats.texels - stats.flow);
  const double flops = (kFlowFlopsPerTexel + kCheckFlopsPerTexel) * texels + kMatchFlopsPerTexel * matched;
  return {withThreads(threads, [in] { relocate(in->t, in->o, in->atlas, RelocateParams{}, in->scales); }),
          {in->texels, 0, flops}};
}

// The three steps' times, as relocate() reports them, on every core.
PartTimes relocateStepTimes(FrameSize s, Device& device, int calls) {
  const auto in = relocateInputs(s, device);
  PartTimes p;
  p.pixels = in->texels;
  for (int call = 0; call <= calls; ++call) {  // the first untimed
    RelocateStats stats;
    relocate(in->t, in->o, in->atlas, RelocateParams{}, in->scales, &stats);
    if (call == 0) continue;
    p.seconds["flow"].push_back(stats.flowSeconds);
    p.seconds["check"].push_back(stats.checkSeconds);
    p.seconds["match"].push_back(stats.matchSeconds);
  }
  return p;
}

// ---------------------------------------------------------------- network layers
struct ConvLayer {
  const char* name;
  Conv2dShape shape;
  int batch, size;
  // Multiply-adds x 2 of the forward; the backward's dW and dx are as many again each.
  double flops() const {
    const double plane = double(shape.outputSize(size)) * shape.outputSize(size);
    return 3 * 2.0 * batch * shape.outChannels * plane * shape.columnRows();
  }
  double bytes() const {  // input, output and their gradients, and the weights, once each
    return 4.0 * (2.0 * batch * size * size * (shape.inChannels + shape.outChannels) +
                  2.0 * shape.columnRows() * shape.outChannels);
  }
  Work work() const { return {double(batch) * size * size, bytes(), flops()}; }
};
const ConvLayer kLayers[] = {
    {"paper_128x128_7x7_32x32_b32", {128, 128, 7, 1, 3, true}, 32, 32},
    {"cpu_32x32_3x3_32x32_b32", {32, 32, 3, 1, 1, true}, 32, 32},
};

std::vector<float> noise(size_t n, uint64_t seed) { return heNormal({int64_t(n)}, 1, 0, seed).data; }

Prepared convLayer(const ConvLayer& c, ConvAlgorithm algorithm, Device* device) {
  struct State {
    TensorPool pool;
    Conv2d conv;
    Tensor x, y, dy, dx;
    State(Device& d, const ConvLayer& c, ConvAlgorithm a)
        : pool(d),
          conv(pool, c.shape, {a}),
          x(pool, {c.batch, c.shape.inChannels, c.size, c.size}),
          y(pool, conv.outputShape(x)),
          dy(pool, y.shape()),
          dx(pool, x.shape()) {}
  };
  auto st = std::make_shared<State>(*device, c, algorithm);
  st->conv.initialise(1, 0.2);
  st->x.upload(noise(st->x.count(), 2));
  st->dy.upload(noise(st->dy.count(), 3));
  return {[st, device] {
            st->conv.forward(st->x, st->y);
            st->conv.backward(st->x, st->dy, &st->dx);
            device->queue().finish();
          },
          c.work()};
}

Prepared convTorch(const ConvLayer& c, bool quick) {
  ScratchFolder scratch("tuv-bench");
  Prepared p;
  p.work = c.work();
  pythonBaseline(convTorchSource(),
                 {"--batch", std::to_string(c.batch), "--in", std::to_string(c.shape.inChannels), "--out",
                  std::to_string(c.shape.outChannels), "--kernel", std::to_string(c.shape.kernel), "--size",
                  std::to_string(c.size), "--threads",
                  std::to_string(std::max(1u, std::thread::hardware_concurrency())), "--seconds", quick ? "0.3" : "2"},
                 "ms_per_pass", scratch, p);
  return p;
}

// The generator's forward + backward of one training step on a batch of 32 x 32 crops.
struct GeneratorPreset {
  const char* name;
  GeneratorShape shape;
  int batch;
};
constexpr int kCrop = 32;

Prepared generatorStep(const GeneratorPreset& p, Device* device) {
  struct State {
    TensorPool pool;
    Generator g;
    Tensor x, out, dOut;
    State(Device& d, const GeneratorPreset& p)
        : pool(d),
          g(pool, p.shape, 1),
          x(pool, {p.batch, p.shape.inputChannels(), kCrop, kCrop}),
          out(pool, x.shape()),
          dOut(pool, x.shape()) {}
  };
  auto st = std::make_shared<State>(*device, p);
  st->x.upload(heNormal(st->x.shape(), 1, 0, 2).data);
  st->dOut.upload(heNormal(st->x.shape(), 1, 0, 3).data);
  const GeneratorShape& s = p.shape;
  const double pixels = double(p.batch) * kCrop * kCrop, taps = double(s.kernel) * s.kernel;
  const double macs = taps * (s.inputChannels() * s.channels + 2.0 * s.blocks * s.channels * s.channels +
                              s.channels * s.outputChannels());
  return {[st, device] {
            st->g.forward(st->x, st->out);
            st->g.backward(st->dOut, nullptr);
            device->queue().finish();
          },
          {pixels, 0, 3 * 2 * pixels * macs}};
}

// benchCases()'s list as it is built.
struct CaseList {
  std::vector<BenchCase> cases;
  void add(std::string family, std::string size, std::string baseline, bool onDevice, std::string what,
           std::function<Prepared(Device*)> prepare) {
    cases.push_back(
        {std::move(family), std::move(size), std::move(baseline), onDevice, std::move(what), std::move(prepare)});
  }
  // A part of `step`'s case timed alone: its row gives its share of the step's time.
  void addPart(std::string family, std::string size, std::string step, bool onDevice, std::string what,
               std::function<Prepared(Device*)> prepare) {
    add(std::move(family), std::move(size), "", onDevice, std::move(what), std::move(prepare));
    cases.back().step = std::move(step);
  }
};

// The warps, the UV step, extend and relocate at one frame size, each after its baseline.
void addFrameCases(CaseList& list, const FrameSize& s, bool quick) {
  const WarpRoutine gather{WarpDirection::Gather, Sampling::Bilinear, {}};
  const WarpRoutine splat{WarpDirection::Splat, Sampling::Bilinear, {}};
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  const int partCalls = quick ? 3 : 7;  // timed calls behind the rows of a step's parts
  const std::string n = s.name();
  list.add("remap_cv", n, "", false, "cv::remap, bilinear: the same lookups as gather",
           [s](Device*) { return remapBaseline(s); });
  list.add("gather", n, "remap_cv/" + n, true, "atlas -> frame, bilinear (kernels/warp.cl)",
           [gather, s](Device* d) { return warpKernel(gather, s, d); });
  list.add("splat_reference", n, "", false, "splat's C++ reference, one thread",
           [s](Device*) { return splatBaseline(s); });
  list.add("splat", n, "splat_reference/" + n, true, "frame -> atlas, normalised bilinear splat",
           [splat, s](Device* d) { return warpKernel(splat, s, d); });
  for (const char* kernel : {"splat_accumulate", "splat_resolve"})
    list.addPart(kernel, n, "splat/" + n, true, std::string("splat's kernel ") + kernel + " alone (its own time)",
                 [s, kernel, partCalls](Device* d) {
                   return partRow("splat " + std::to_string(reinterpret_cast<uintptr_t>(d)) + " " + s.name(), kernel,
                                  [&] { return splatPassTimes(s, *d, partCalls); });
                 });
  list.add("uvopt_torch", n, "", false, "the same objective and Adam step in PyTorch (CPU)",
           [s, quick](Device*) { return uvoptTorch(s, quick ? 2 : 5); });
  list.add("uvopt_step", n, "uvopt_torch/" + n, true, "one UV-optimization step: passes + Adam (kernels/uvopt.cl)",
           [s](Device* d) { return uvoptStep(s, d); });
  for (const std::string& kernel : UvOptimizer::adamStepKernels())
    list.addPart(kernel, n, "uvopt_step/" + n, true, "the UV step's pass " + kernel + " alone (its kernel's own time)",
                 [s, kernel, partCalls](Device* d) {
                   return partRow("uvopt " + std::to_string(reinterpret_cast<uintptr_t>(d)) + " " + s.name(), kernel,
                                  [&] { return uvoptPassTimes(s, *d, partCalls); });
                 });
  list.add("extend_1_thread", n, "", false, "UV extension (Ceres mass-spring), one thread",
           [s](Device*) { return extendFrame(s, 1); });
  list.add("extend", n, "extend_1_thread/" + n, false,
           "UV extension of a synthetic frame, " + std::to_string(cores) + " threads",
           [s](Device*) { return extendFrame(s, 0); });
  list.add("relocate_1_thread", n, "", false, "relocation flow + check + match, one thread",
           [s](Device* d) { return relocateFrame(s, 1, d); });
  list.add("relocate", n, "relocate_1_thread/" + n, false, "relocation of a synthetic frame's texture (per texel)",
           [s](Device* d) { return relocateFrame(s, 0, d); });
  for (const char* step : {"flow", "check", "match"})
    list.addPart(std::string("relocate_") + step, n, "relocate/" + n, false,
                 std::string("relocation's ") + step + " step alone, every core (relocate()'s own timing)",
                 [s, step, partCalls](Device* d) {
                   return partRow("relocate " + s.name(), step, [&] { return relocateStepTimes(s, *d, partCalls); });
                 });
}

// The convolution layers against PyTorch and clBLAST, and G's training step.
void addNetworkCases(CaseList& list, bool quick) {
  for (const ConvLayer& c : kLayers) {
    list.add("conv_torch", c.name, "", false, "Conv2d forward + backward in PyTorch (CPU)",
             [&c, quick](Device*) { return convTorch(c, quick); });
    list.add("conv_packed", c.name, std::string("conv_torch/") + c.name, true, "Conv2d forward + backward, packed GEMM",
             [&c](Device* d) { return convLayer(c, ConvAlgorithm::Packed, d); });
    if (!quick || c.shape.kernel < 7)  // clBLAST takes 10 s a call for the paper layer on PoCL
      list.add("conv_clblast", c.name, std::string("conv_torch/") + c.name, true, "Conv2d forward + backward, clBLAST",
               [&c](Device* d) { return convLayer(c, ConvAlgorithm::ClBlast, d); });
  }
  static const GeneratorPreset cpu{"cpu_b24", GeneratorShape::cpu(), 24},
      paper{"paper_b32", GeneratorShape::paper(), 32};
  list.add("generator_step", cpu.name, "", true, "G forward + backward, one training step (cpu preset)",
           [](Device* d) { return generatorStep(cpu, d); });
  if (!quick)
    list.add("generator_step", paper.name, "", true, "G forward + backward, one training step (paper preset)",
             [](Device* d) { return generatorStep(paper, d); });
}
}  // namespace

std::vector<BenchCase> benchCases(bool quick) {
  CaseList list;
  for (const FrameSize& s : kSizes) addFrameCases(list, s, quick);
  addNetworkCases(list, quick);
  return list.cases;
}

}  // namespace bench
}  // namespace tuv
