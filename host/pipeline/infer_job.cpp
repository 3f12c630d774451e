#include "host/pipeline/infer_job.hpp"

#include <algorithm>
#include <optional>

#include "host/core/errors.hpp"
#include "host/io/finished_outputs.hpp"
#include "host/io/frame_input.hpp"
#include "host/io/iuv_io.hpp"
#include "host/masks/clip_masks.hpp"
#include "host/networks/inference.hpp"
#include "host/pipeline/smooth_job.hpp"
#include "host/pipeline/train_job.hpp"

namespace tuv {

void InferJob::declare(ParamTable& t) {
  t.add("tile_pixels", tilePixels,
        "output pixels per forward of G (larger frames go in tiles; the memory G needs grows with it)",
        Range::between(1024, 1e9));
  t.add("temporal_mean", temporalMean,
        "each pixel's U, V of P^g averaged over G's frames t-R..t+R whose part there is frame t's (tuv smooth's mean, "
        "on G's output; G's own frames go to OUT/generator/); 0 = G's frames as they are",
        Range::between(0, 50))
      .keyedOnlyWhenChanged(0);
}

namespace {
// Per device: G with the model's weights, and what to do with a frame.
template <class Fn>
WorkerFactory generatorWorkers(const GeneratorShape& shape, const fs::path& model, Fn fn) {
  struct Worker : FrameWorker {
    TensorPool pool;
    Generator g;
    Fn fn;
    Worker(Device& d, const GeneratorShape& s, const fs::path& m, Fn f) : pool(d), g(pool, s, 0), fn(std::move(f)) {
      loadGenerator(m, g);
    }
    void process(size_t frame) override { fn(pool, g, frame); }
  };
  return [shape, model, fn](Device& d) -> std::unique_ptr<FrameWorker> {
    return std::make_unique<Worker>(d, shape, model, fn);
  };
}

// The frames within `radius` of any of `frames` (sorted), of a sequence of n.
std::vector<size_t> withinRadius(const std::vector<size_t>& frames, size_t radius, size_t n) {
  std::vector<size_t> near;
  for (size_t t : frames)
    for (size_t k = t >= radius ? t - radius : 0; k <= std::min(n - 1, t + radius); ++k)
      if (near.empty() || k > near.back()) near.push_back(k);
  return near;
}

// What one forward of G may hold, halo included: the input pixels that leave half the smallest
// device's memory free (G keeps its activations). A corrupt or foreign generator is refused here,
// before any output is made.
int64_t forwardPixels(const InferJob& job, const TrainedModel& model) {
  const auto devices = openDevices(effectiveDeviceSpec(job.devices));
  TensorPool pool(*devices.front());
  Generator probe(pool, model.options.generatorShape(), 0);
  loadGenerator(job.model, probe);
  uint64_t memory = 0;
  for (const auto& d : devices)
    if (d->info().globalMemory > 0) memory = memory ? std::min(memory, d->info().globalMemory) : d->info().globalMemory;
  const int64_t inputPixels = int64_t(memory / 2) / generatorBytesPerPixel(model.options.generatorShape());
  if (memory && inputPixels < 1024)
    throw UsageError("infer: " + devices.front()->info().name + " cannot hold G's activations for a 32 x 32 tile");
  return inputPixels;
}

// Each frame's name and raw IUV: the frames' names when they are given, else the files'.
struct InferInput {
  std::optional<FrameSequence> frames;
  std::vector<std::string> names;
  std::vector<fs::path> iuvFiles;
  MaskOptions masks;
};
InferInput inferInput(const InferJob& job) {
  InferInput in;
  if (!job.frames.empty()) {
    in.frames = FrameSequence::open(job.frames);
    in.names = in.frames->names();
    in.iuvFiles = pairIuvFiles(in.names, job.iuv);
    in.masks = withClipMasks(job.masks, *in.frames, job.iuv, job.quiet);
  } else {
    in.iuvFiles = listIuvFiles(job.iuv);
    for (const fs::path& f : in.iuvFiles) in.names.push_back(frameKey(f));
  }
  return in;
}

}  // namespace

JobReport runInferJob(const InferJob& job) {
  validateOptions(job);
  if (job.frames.empty() && !job.masks.folder.empty())
    throw UsageError("infer: --masks bounds P^g by the masks of --frames: give --frames too");
  checkDeviceSpec(job.devices);
  const TrainedModel model = readTrainedModel(job.model);
  const int64_t inputPixels = forwardPixels(job, model);
  const InferInput input = inferInput(job);
  const std::optional<FrameSequence>& frames = input.frames;
  const std::vector<std::string>& names = input.names;
  const std::vector<fs::path>& iuvFiles = input.iuvFiles;
  makeOutputFolder(job.out);
  const FileLock writing = claimOutputFolder(job.out, job.record);
  if (job.png) makeOutputFolder(job.out / "png");
  std::vector<fs::path> outputs, generated;  // P^g; G's own frames (OUT/generator/ with the temporal mean)
  const size_t radius = static_cast<size_t>(job.temporalMean);
  if (radius > 0) makeOutputFolder(job.out / "generator");
  for (const std::string& name : names) {
    outputs.push_back(job.out / (name + ".npy"));
    generated.push_back(radius > 0 ? job.out / "generator" / (name + ".npy") : outputs.back());
  }
  const std::vector<size_t> selected = job.shard.select(iuvFiles.size());
  const std::vector<size_t> pending = pendingOf(selected, outputs);
  // With the temporal mean, G's frames within the radius of those pending (past a shard's ends).
  const std::vector<size_t> needed = radius > 0 ? withinRadius(pending, radius, iuvFiles.size()) : pending;
  const std::vector<size_t> toGenerate = pendingOf(needed, generated);
  const InferenceOptions inference{model.options.every, job.tilePixels, inputPixels, model.inputMap};
  const int context = model.options.context;
  auto write = [&](size_t k, const UvMap& map, const fs::path& marker) {
    std::vector<fs::path> written;
    if (job.png && marker == outputs[k]) {
      written.push_back(job.out / "png" / (names[k] + "_IUV.png"));
      writeIuvPng(written.back(), map);
    }
    writeIuvNpy(marker, map);  // last: the frame's marker
    FinishedOutputs::record(marker.parent_path(), marker, written);
  };
  auto process = [&](TensorPool& pool, Generator& g, size_t k) {
    UvMap map;
    // Frame k's raw IUV and, with context, its neighbours' (past a shard's ends too).
    if (frames) {  // G sees the raw IUV as in training (nothing dropped); the mask bounds its output
      FrameInput in = loadFrameInput(*frames, k, iuvFiles[k], input.masks, false);
      map = generateIuv(pool, g, withNeighbours(std::move(in.uv), iuvFiles, k, context), inference, in.mask);
    } else {
      map = generateIuv(pool, g, withNeighbours(readIuv(iuvFiles[k]), iuvFiles, k, context), inference);
    }
    write(k, map, generated[k]);
  };
  JobReport report;
  report.frames = selected.size();
  report.run = runOnDevices("infer", job.devices, job.quiet, toGenerate, selected.size() - pending.size(),
                            generatorWorkers(model.options.generatorShape(), job.model, process));
  if (radius > 0) {
    WindowReader reader(generated);
    for (size_t k : pending) write(k, reader.meanAt(k, radius), outputs[k]);
  }
  for (size_t k : selected) report.outputs.push_back(outputs[k]);
  return report;
}

}  // namespace tuv
